"""Does TD2GN learn without a target network (``tau=1.0``, fig. 3.4's "noTN") once its actor is normalized?

Pendulum-v1, 5k steps (1000 random, then 4000 updates: the budget of tests/test_learning.py), the compiled update,
3 seeds, then 10 deterministic evaluation episodes. The evaluation also counts how often the actor's action lies at
the bound of the action space (``|a| > 0.99 * high``): a collapsed actor saturates.

    python benchmarks/measure/no_target_network_actor.py --output benchmarks/results/no_target_network_actor.md
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from contenders import machine, write_report
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_stabq import TD2GN, TD2GNThesis

STEPS = 5_000
# label -> (algorithm, its arguments); tau 1.0 everywhere but the reference row (TD2GN's defaults, tau 0.02)
CONFIGS: dict[str, tuple[type, dict[str, Any]]] = {
    "TD2GN defaults (tau 0.02), for reference": (TD2GN, {}),
    "TD2GN, tau 1 (GroupNorm actor, lr 1e-3)": (TD2GN, {"tau": 1.0}),
    "TD2GN, tau 1, lr 3e-4": (TD2GN, {"tau": 1.0, "learning_rate": 3e-4}),
    "TD2GN, tau 1, actor_norm=None": (TD2GN, {"tau": 1.0, "policy_kwargs": {"actor_norm": None}}),
    "TD2GNThesis, tau 1 (fig. 3.4's noTN)": (TD2GNThesis, {"tau": 1.0}),
}


def train_and_evaluate(algo: type, kwargs: dict[str, Any], seed: int) -> tuple[float, float]:
    """The evaluated mean return after ``STEPS`` steps, and the fraction of evaluation actions at the bound."""
    model = algo("MlpPolicy", "Pendulum-v1", learning_starts=1_000, seed=seed, compile_update=True, **kwargs)
    model.learn(STEPS)
    high = model.action_space.high
    at_bound: list[float] = []

    def count(locals_: dict[str, Any], _globals: dict[str, Any]) -> None:
        at_bound.append(float(np.mean(np.abs(locals_["actions"]) > 0.99 * high)))

    mean_return, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=10, callback=count)
    return float(mean_return), float(np.mean(at_bound))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output", default=None)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    th.set_num_threads(1)
    lines = [
        "# TD2GN without a target network (tau 1.0) and the GroupNorm actor, Pendulum-v1",
        "",
        f"Command: `python benchmarks/measure/no_target_network_actor.py --output {args.output}`; {STEPS} steps"
        f" (1000 random), the compiled update, one thread, seeds 0-{args.seeds - 1}, 10 deterministic evaluation"
        f" episodes each; {machine()}. A random policy scores about -1200; the learning checks ask for -400.",
        "",
        "| configuration | mean return per seed | mean over seeds | evaluation actions at the bound |",
        "|---|---|---|---|",
    ]
    for label, (algo, kwargs) in CONFIGS.items():
        results = [train_and_evaluate(algo, kwargs, seed) for seed in range(args.seeds)]
        returns = ", ".join(f"{r:.1f}" for r, _ in results)
        bound = ", ".join(f"{b:.0%}" for _, b in results)
        mean = np.mean([r for r, _ in results])
        lines.append(f"| {label} | {returns} | {mean:.1f} | {bound} |")
        print(lines[-1], flush=True)
    write_report(lines, Path(args.output) if args.output else None)


if __name__ == "__main__":
    main()
