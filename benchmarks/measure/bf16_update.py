"""What ``precision="bf16"`` costs on this machine: one TD2GN gradient step (HalfCheetah-v4's shapes, batch 256,
[256, 256] networks, eager, one thread) in float32 and under bfloat16 autocast, interleaved, and whether the CPU
multiplies bfloat16 natively (``sb3_stabq.update.precision.native_bf16``). On a CPU without native bfloat16 the
products are emulated; there ``"auto"`` stays float32.

    python benchmarks/measure/bf16_update.py --output benchmarks/results/bf16_update.md
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path

import torch as th
from contenders import machine, write_report

from sb3_stabq import TD2GN
from sb3_stabq.update.precision import autocast, native_bf16


def step_ms(model: TD2GN, bf16: bool, steps: int) -> float:
    """Milliseconds per eager gradient step (sampling included), after two warm-up steps."""
    step, lr = model._gradient_step, th.tensor(3e-4)
    samples = [model.replay_buffer.sample(256) for _ in range(steps + 2)]
    with autocast(model.device, bf16):
        for data in samples[:2]:
            step(data, lr)
        start = time.perf_counter()
        for data in samples[2:]:
            step(data, lr)
    return 1000 * (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output", type=Path, default=None)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=20)
    args = parser.parse_args()
    th.set_num_threads(1)
    warnings.simplefilter("ignore", RuntimeWarning)
    model = TD2GN("MlpPolicy", "HalfCheetah-v4", learning_starts=1000, seed=0, compile_update=False)
    model.learn(1000)
    model.policy.set_training_mode(True)
    times: dict[str, list[float]] = {"fp32": [], "bf16": []}
    for _ in range(args.rounds):
        for name in times:
            times[name].append(step_ms(model, name == "bf16", args.steps))
    fp32, bf16 = (statistics.median(times[name]) for name in ("fp32", "bf16"))
    lines = [
        '# `precision="bf16"` on this machine: one eager TD2GN gradient step',
        "",
        f"Command: `python benchmarks/measure/bf16_update.py --output {args.output}` ({args.rounds} interleaved rounds of "
        f"{args.steps} steps, medians); {machine()}; native bfloat16: {native_bf16(th.device('cpu'))}.",
        "",
        "| precision | ms per step (rounds) | median | against fp32 |",
        "|---|---|---|---|",
        f"| fp32 | {', '.join(f'{t:.1f}' for t in times['fp32'])} | {fp32:.1f} | 1.00 |",
        f"| bf16 | {', '.join(f'{t:.1f}' for t in times['bf16'])} | {bf16:.1f} | {bf16 / fp32:.2f} |",
    ]
    write_report(lines, args.output)


if __name__ == "__main__":
    main()
