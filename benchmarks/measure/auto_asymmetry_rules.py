"""Rules for ``asymmetry="auto"``, measured before choosing one (issues 23 and 36).

- ``calibration``: the package's rule (``sb3_stabq.update.asymmetry``): alpha follows the critic's bias against the
  discounted returns observed in the replay buffer (after ACC, Dorka et al. 2022), its excursion leaking back to the
  initial alpha (the rule's second version, issue 36);
- ``calibration, first version``: the same without the leak (issue 23's rule);
- ``bandit``: a prototype, here only: EXP3 over the fixed alphas {0.3, 0.5, 0.7, 0.9}, rewarded by the change of the
  mean episode return between two adjustments (after TOP, Moskovitz et al. 2021, which picks its optimism per
  episode this way).

Two measurements on Pendulum-v1 (TD2GN, every 1000 steps an adjustment, as the package does):
1. a known bias: critics started at +1000 (over-estimating returns in about [-800, 0]) or -3000 (under-estimating):
   alpha after 4.5k steps (it should rise, resp. fall);
2. learning: the final return (10 deterministic episodes) after 10k steps, 3 seeds, against fixed alpha 0.5.

    python benchmarks/measure/auto_asymmetry_rules.py --output benchmarks/results/auto_asymmetry_rules.md
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from contenders import machine, write_report
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_stabq import TD2GN
from sb3_stabq.update import asymmetry as auto

ARMS = (0.3, 0.5, 0.7, 0.9)
EXP3_RATE = 0.3


class BanditTD2GN(TD2GN):
    """TD2GN whose ``asymmetry="auto"`` is an EXP3 bandit over :data:`ARMS` (the prototype rule)."""

    def _adjust_asymmetry(self) -> None:
        if self._next_asymmetry_update == 0:
            self._next_asymmetry_update = self.learning_starts + auto.WARMUP_STEPS
            self._weights = np.zeros(len(ARMS))
            self._arm: int | None = None
            self._previous_return: float | None = None
        if self.num_timesteps < self._next_asymmetry_update:
            return
        self._next_asymmetry_update = self.num_timesteps + auto.UPDATE_EVERY
        mean_return = float(np.mean([info["r"] for info in self.ep_info_buffer])) if self.ep_info_buffer else 0.0
        probabilities = np.exp(self._weights - self._weights.max())
        probabilities /= probabilities.sum()
        if self._arm is not None and self._previous_return is not None:
            change = (mean_return - self._previous_return) / (abs(self._previous_return) + 1e-6)
            reward = max(-1.0, min(1.0, change))
            self._weights[self._arm] += EXP3_RATE * reward / probabilities[self._arm]  # importance-weighted
            probabilities = np.exp(self._weights - self._weights.max())
            probabilities /= probabilities.sum()
        self._arm = int(np.random.default_rng(self.num_timesteps).choice(len(ARMS), p=probabilities))
        self._previous_return = mean_return
        self.asymmetry_tensor.fill_(ARMS[self._arm])


def _model(rule: str, seed: int, shift: float = 0.0) -> TD2GN:
    cls = BanditTD2GN if rule == "bandit" else TD2GN
    asymmetry: Any = 0.5 if rule == "fixed 0.5" else "auto"
    model = cls("MlpPolicy", "Pendulum-v1", asymmetry=asymmetry, learning_starts=500, seed=seed, compile_update=False)
    if rule == "calibration, first version":
        model._calibrator = dataclasses.replace(model._calibrator, leak=0.0)
    if shift:
        with th.no_grad():
            model.critic.q_net.head.bias.add_(shift)
            model.critic_target.load_state_dict(model.critic.state_dict())
    return model


def known_bias(rule: str, shift: float) -> list[float]:
    """alpha after each adjustment of a 4.5k-step run whose critics start ``shift`` away from zero."""
    model = _model(rule, seed=0, shift=shift)
    alphas = []
    for steps in (2501, 3501, 4501):
        model.learn(steps - model.num_timesteps, reset_num_timesteps=False)
        alphas.append(float(model.asymmetry_tensor))
    return alphas


def learning(rule: str, seed: int, steps: int) -> float:
    model = _model(rule, seed)
    model.learn(steps)
    mean_return, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=10, deterministic=True)
    return float(mean_return)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output", default=None)
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    th.set_num_threads(1)
    start = time.time()
    lines = [
        '# `asymmetry="auto"`: the rules measured (Pendulum-v1, TD2GN)',
        "",
        f"Command: `python benchmarks/measure/auto_asymmetry_rules.py --output {args.output}` (steps {args.steps}, seeds "
        f"{args.seeds}); {machine()}, one thread.",
        "",
        "## 1. A known bias: alpha after the adjustments at 2.5k, 3.5k and 4.5k steps (from 0.5)",
        "",
        "| rule | critics start at +1000 (over-estimate: alpha should rise) | at -3000 (under-estimate: should fall) |",
        "|---|---|---|",
    ]
    for rule in ("calibration", "calibration, first version", "bandit"):
        over, under = (known_bias(rule, shift) for shift in (1000.0, -3000.0))
        lines.append(f"| {rule} | {', '.join(f'{a:.3f}' for a in over)} | {', '.join(f'{a:.3f}' for a in under)} |")
        print(lines[-1], flush=True)
    lines += [
        "",
        f"## 2. Learning: final return after {args.steps} steps (10 deterministic episodes), seeds 0..{args.seeds - 1}",
        "",
        "| rule | per seed | mean |",
        "|---|---|---|",
    ]
    for rule in ("fixed 0.5", "calibration", "calibration, first version", "bandit"):
        scores = [learning(rule, seed, args.steps) for seed in range(args.seeds)]
        lines.append(f"| {rule} | {', '.join(f'{s:.0f}' for s in scores)} | {np.mean(scores):.0f} |")
        print(lines[-1], flush=True)
    lines += ["", f"Wall time: {math.ceil((time.time() - start) / 60)} min (the cores were shared with training runs)."]
    write_report(lines, Path(args.output) if args.output else None)


if __name__ == "__main__":
    main()
