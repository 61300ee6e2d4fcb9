"""What ``asymmetry="auto"`` costs: one adjustment (every 1000 steps) against the 1000 eager gradient steps it sits
among, on HalfCheetah-v4 with TD2GN's defaults (a buffer of 20k transitions, 1000-step episodes truncated by the
time limit). Interleaved rounds, medians.

    python benchmarks/measure/auto_asymmetry_cost.py --output benchmarks/results/auto_asymmetry_cost.md
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch as th
from contenders import machine, write_report
from stable_baselines3.common.logger import configure

from sb3_stabq import TD2GN


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output", default=None)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    th.set_num_threads(1)
    model = TD2GN("MlpPolicy", "HalfCheetah-v4", asymmetry="auto", learning_starts=20_000, seed=0, compile_update=False)
    model.learn(20_000)  # collection only: a buffer of 20 finished episodes
    model.set_logger(configure(None, []))
    adjust, steps = [], []
    for _ in range(args.rounds):
        model._next_asymmetry_update = model.num_timesteps  # due now
        start = time.perf_counter()
        model._adjust_asymmetry()
        adjust.append(time.perf_counter() - start)
        model._next_asymmetry_update = 10**12
        start = time.perf_counter()
        model.train(gradient_steps=1000, batch_size=256)
        steps.append(time.perf_counter() - start)
    adjust_ms, steps_ms = 1000 * float(np.median(adjust)), 1000 * float(np.median(steps))
    lines = [
        '# What `asymmetry="auto"` costs (TD2GN, HalfCheetah-v4, eager update, one thread)',
        "",
        f"Command: `python benchmarks/measure/auto_asymmetry_cost.py --output {args.output}`; {args.rounds} interleaved"
        f" rounds, medians; {machine()}.",
        "",
        "| one adjustment (every 1000 steps) | 1000 gradient steps | ratio |",
        "|---|---|---|",
        f"| {adjust_ms:.1f} ms | {steps_ms:.0f} ms | {adjust_ms / steps_ms:.4f} |",
    ]
    write_report(lines, Path(args.output) if args.output else None)


if __name__ == "__main__":
    main()
