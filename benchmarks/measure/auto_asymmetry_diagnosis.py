"""Why ``asymmetry="auto"`` raised alpha on BipedalWalker-v3 (issue 36): the critic's relative bias b measured three ways
beside the rule, every 1000 steps, by a read-only callback, while AQL trains with ``asymmetry="auto"``:

- ``rule``: what the rule computed at its last adjustment (``train/q_bias``: the newest 5000 replay rows, the
  returns of the behaviour policy, exploration noise included, warm-up rows included);
- ``after_learning_starts``: the same rows without the warm-up's (``learning_starts``) uniformly random actions;
- ``greedy``: short noise-free rollouts of the current actor on a separate copy of the environment (its own seed):
  b of Q(s_t, pi(s_t)) against the discounted return of the rest of the rollout, a time limit's tail bootstrapped by
  the target critic as the rule does. This is the policy the critic values.

The callback changes nothing the training computes: the copy has its own environment and random state, the actor
and critic are only evaluated, and the replay buffer is only read. Alongside: the mean undiscounted return and length
of the finished training episodes (noisy) and of the greedy rollouts.

    python benchmarks/measure/auto_asymmetry_diagnosis.py --seeds 0 1 2 --steps 60000 \\
        --output benchmarks/results/auto_asymmetry_diagnosis

Each seed trains in its own process (one thread) and writes ``seed_<s>.npz``; the report (``README.md``'s table is
written by hand from ``summary.md``) is ``summary.md`` and ``bias.png``.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from sb3_stabq import AQL
from sb3_stabq.update.asymmetry import (
    LEAK,
    AsymmetryCalibrator,
    asymmetry_step,
    monte_carlo_returns,
    relative_q_bias,
    tail_horizon,
)

ENV_ID = "BipedalWalker-v3"
EVERY = 1000
ROLLOUTS = 2  # greedy rollouts per measurement
ROLLOUT_STEPS = 600  # each at most this long: with gamma 0.99 the first 300 steps of a truncated one count


class BiasDiagnosis(BaseCallback):
    """Every ``EVERY`` steps from ``learning_starts`` on, b by the three ways of the module docstring."""

    def __init__(self, env_id: str, seed: int) -> None:
        super().__init__()
        self.copy = gym.make(env_id)
        self.seed = seed
        self.rows: list[dict[str, float]] = []
        self.episode_returns: list[tuple[int, float, int]] = []

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            if "episode" in info:
                self.episode_returns.append((self.num_timesteps, float(info["episode"]["r"]), int(info["episode"]["l"])))
        model = self.model
        if self.num_timesteps < model.learning_starts + EVERY or self.num_timesteps % EVERY:
            return True
        training = model.policy.training
        model.policy.set_training_mode(False)
        row = {"step": float(self.num_timesteps), "alpha": float(model.asymmetry_tensor), "rule": float(model._q_bias)}
        for name, since in (("all_rows", 0), ("after_learning_starts", model.learning_starts)):
            points = model._monte_carlo_points(AsymmetryCalibrator(model.gamma, since_step=since))
            row[name] = float("nan") if points is None else self._bias(*points)
        row.update(self._greedy())
        recent = [r for step, r, _ in self.episode_returns if step > self.num_timesteps - 5 * EVERY]
        row["train_return"] = float(np.mean(recent)) if recent else float("nan")
        self.rows.append(row)
        model.policy.set_training_mode(training)
        return True

    def _bias(self, observations, actions, returns) -> float:
        with th.no_grad():
            q_values = self.model.critic(observations, actions).amin(dim=0).squeeze(-1)
        return relative_q_bias(q_values, returns)

    def _greedy(self) -> dict[str, float]:
        """b of the noise-free actor on ``ROLLOUTS`` rollouts of the copy, and their mean return and length."""
        model = self.model
        target = model.critic if model.critic_target is None else model.critic_target
        horizon = tail_horizon(model.gamma)
        all_q, all_g, lengths, totals = [], [], [], []
        for index in range(ROLLOUTS):
            observation, _ = self.copy.reset(seed=self.seed * 100_000 + self.num_timesteps + index)
            observations, rewards, terminated = [observation], [], False
            for _ in range(ROLLOUT_STEPS):
                action, _ = model.predict(observation, deterministic=True)
                observation, reward, terminated, truncated, _ = self.copy.step(action)
                observations.append(observation)
                rewards.append(reward)
                if terminated or truncated:
                    break
            steps = len(rewards)
            states = th.as_tensor(np.array(observations), dtype=th.float32)
            with th.no_grad():
                tail = target(states[-1:], model.actor(states[-1:])).amin(dim=0).squeeze()
                q_values = model.critic(states[:-1], model.actor(states[:-1])).amin(dim=0).squeeze(-1)
            dones = np.zeros((steps, 1))
            dones[-1] = 1.0
            timeouts = dones * (0.0 if terminated else 1.0)
            tail_values = np.full((steps, 1), float(tail))
            returns, eligible = monte_carlo_returns(
                np.array(rewards)[:, None], dones, timeouts, tail_values, model.gamma, horizon
            )
            keep = eligible[:, 0]
            all_q.append(q_values[th.as_tensor(keep)])
            all_g.append(th.as_tensor(returns[keep, 0], dtype=th.float32))
            lengths.append(steps)
            totals.append(float(np.sum(rewards)))
        q, g = th.cat(all_q), th.cat(all_g)
        bias = relative_q_bias(q, g) if len(g) else float("nan")
        return {"greedy": bias, "greedy_return": float(np.mean(totals)), "greedy_length": float(np.mean(lengths))}


def train(seed: int, steps: int, output: Path) -> None:
    th.set_num_threads(1)
    diagnosis = BiasDiagnosis(ENV_ID, seed)
    model = AQL("MlpPolicy", ENV_ID, asymmetry="auto", seed=seed)  # AQL's zoo entry is its class defaults
    start = time.time()
    model.learn(steps, callback=diagnosis)
    keys = list(diagnosis.rows[0])
    episodes = np.array(diagnosis.episode_returns, dtype=float).reshape(-1, 3)
    np.savez(
        output / f"seed_{seed}.npz",
        **{key: np.array([row[key] for row in diagnosis.rows]) for key in keys},
        episodes=episodes,
        wall_s=time.time() - start,
    )


def report(output: Path, seeds: list[int]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    runs = {seed: dict(np.load(output / f"seed_{seed}.npz")) for seed in seeds}
    figure, axes = plt.subplots(2, len(seeds), figsize=(5 * len(seeds), 6.5), squeeze=False, sharex=True)
    for column, (seed, run) in enumerate(runs.items()):
        for name in ("rule", "all_rows", "after_learning_starts", "greedy"):
            axes[0][column].plot(run["step"], np.clip(run[name], -2, 2), label=name)
        axes[0][column].axhline(0.0, color="black", linewidth=0.6)
        axes[0][column].set(title=f"seed {seed}: b (clipped to [-2, 2])", ylim=(-2, 2))
        axes[1][column].plot(run["step"], run["alpha"], color="black", label="alpha")
        twin = axes[1][column].twinx()
        twin.plot(run["step"], run["train_return"], label="training episodes' return", color="tab:red")
        twin.plot(run["step"], run["greedy_return"], label="greedy rollouts' return", color="tab:green")
        axes[1][column].set(xlabel="environment steps", ylabel="alpha", ylim=(0, 1))
        twin.set_ylabel("return")
    axes[0][0].legend(fontsize=7)
    figure.legend(*twin.get_legend_handles_labels(), loc="lower right", fontsize=7)
    figure.tight_layout()
    figure.savefig(output / "bias.png", dpi=110)
    lines = [
        f"# b four ways on {ENV_ID}, AQL asymmetry='auto' (issue 36)",
        "",
        f"`python benchmarks/measure/auto_asymmetry_diagnosis.py --seeds {' '.join(map(str, seeds))} "
        f"--steps {int(runs[seeds[0]]['step'][-1])} --output {output}`. b = mean(Q - G) / mean|G|; `rule`: the rule's "
        "own value at its last adjustment; `all_rows`: the rule recomputed now (the newest 5000 rows); "
        "`after_learning_starts`: those rows without the warm-up's; `greedy`: noise-free rollouts of the actor "
        f"({ROLLOUTS} of at most {ROLLOUT_STEPS} steps). Mean over each 10k-step block, per seed.",
        "",
        "| seed | steps | alpha | rule | all_rows | after_learning_starts | greedy | training return | greedy return "
        "| greedy length |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for seed, run in runs.items():
        for start in range(0, int(run["step"][-1]), 10_000):
            block = (run["step"] > start) & (run["step"] <= start + 10_000)
            if not block.any():
                continue
            cells = [f"{np.nanmean(run[key][block]):.2f}" for key in
                     ("alpha", "rule", "all_rows", "after_learning_starts", "greedy")]  # fmt: skip
            cells += [f"{np.nanmean(run[key][block]):.0f}" for key in ("train_return", "greedy_return", "greedy_length")]
            lines.append(f"| {seed} | {start + 1}-{start + 10_000} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## The rule's two versions on these biases (open loop)",
        "",
        "Alpha that each version gives to the sequence of b the runs measured at their adjustments (`rule`, one per "
        "1000 steps from 13000), from 0.5. Open loop: b itself came from the first version's alpha. The first "
        f"version's replay is checked against the runs' own alpha. The second leaks {LEAK} of the excursion per "
        "adjustment (`sb3_stabq.update.asymmetry`).",
        "",
        "| seed | version | alpha at 20k | 30k | 40k | 50k | 60k | highest |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for seed, run in runs.items():
        adjustments = run["step"] >= 13_000
        steps, biases = run["step"][adjustments], run["rule"][adjustments]
        for version, leak in (("first (recorded)", None), ("first (replayed)", 0.0), ("second", LEAK)):
            if leak is None:
                alphas = run["alpha"][adjustments]
            else:
                alpha, trajectory = 0.5, []
                for bias in biases:
                    alpha = asymmetry_step(alpha, float(bias), 0.5, leak) if np.isfinite(bias) else alpha
                    trajectory.append(alpha)
                alphas = np.array(trajectory)
            at = [f"{alphas[np.searchsorted(steps, s)]:.2f}" if s <= steps[-1] else "-" for s in (2e4, 3e4, 4e4, 5e4, 6e4)]
            lines.append(f"| {seed} | {version} | " + " | ".join(at) + f" | {alphas.max():.2f} |")
    lines += ["", "![b and alpha over training](bias.png)", ""]
    walls = ", ".join(f"{float(run['wall_s']) / 60:.0f} min" for run in runs.values())
    lines += [f"Wall-clock per seed (sharing the cores with other runs): {walls}.", ""]
    (output / "summary.md").write_text("\n".join(lines))
    print("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=60_000)
    parser.add_argument("--output", type=Path, default=Path("benchmarks/results/auto_asymmetry_diagnosis"))
    parser.add_argument("--seed-only", type=int, default=None, help=argparse.SUPPRESS)  # one seed, in a child process
    parser.add_argument("--report-only", action="store_true", help="write the report from the seeds' npz files")
    args = parser.parse_args()
    args.output.mkdir(parents=True, exist_ok=True)
    if args.seed_only is not None:
        train(args.seed_only, args.steps, args.output)
        return
    if not args.report_only:
        todo = [seed for seed in args.seeds if not (args.output / f"seed_{seed}.npz").exists()]
        command = [sys.executable, __file__, "--steps", str(args.steps), "--output", str(args.output), "--seed-only"]
        with concurrent.futures.ThreadPoolExecutor(len(todo) or 1) as pool:
            for done in pool.map(lambda seed: subprocess.run([*command, str(seed)], check=False), todo):
                if done.returncode:
                    raise SystemExit(f"a seed failed: {done.args}")
    report(args.output, args.seeds)


if __name__ == "__main__":
    main()
