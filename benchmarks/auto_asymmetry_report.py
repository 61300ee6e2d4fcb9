"""The reading of ``zoo_configs/auto_asymmetry_1e5.yml`` (issue 23): AQL with ``asymmetry="auto"`` against the alpha
grid on cheetah-run and against DDPG-GN (alpha 0.5) and TD2-GN of the chapter-3 suite, by the suite's verdict rules,
and alpha over training per run (``train/asymmetry`` in the zoo's log tables).

    python benchmarks/auto_asymmetry_report.py benchmarks/results/auto_asymmetry_1e5 \\
        --grid benchmarks/results/tune_alpha_cheetah_run_1e5/study.db --chapter3 benchmarks/results/chapter3_ablations_1e5

Writes ``claims.md`` and ``alpha.png`` into the results folder.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sb3_stabq.bench.aggregate import Curves, interval_relation, iqm_interval, load_curves
from sb3_stabq.bench.suite import load_suite
from sb3_stabq.bench.tune_alpha import alpha_scores

CHEETAH_RUN = "dm_control/cheetah-run-v0"
GRID_STUDY = "aql-cheetah-run-1e5"
ROW = re.compile(r"^\|\s*(\S+)\s*\|\s*(\S*)\s*\|$")


def logged_values(log: str, key: str) -> list[tuple[int, float]]:
    """``(time/total_timesteps, key)`` of every SB3 log table in ``log`` that has both (``key`` as ``section/name``),
    sorted by step, the last table of a step kept (a resumed run repeats the steps after its checkpoint)."""
    found: dict[int, float] = {}
    section, table = "", {}
    for line in log.splitlines():
        match = ROW.match(line.strip())
        if match is None:
            if line.startswith("---") and "time/total_timesteps" in table and key in table:
                found[int(float(table["time/total_timesteps"]))] = float(table[key])
            if line.startswith("---"):
                section, table = "", {}
            continue
        name, value = match.groups()
        if name.endswith("/") and not value:
            section = name
        else:
            table[section + name] = value
    return sorted(found.items())


def at_step(steps: np.ndarray, values: np.ndarray, step: int) -> float:
    """The first logged value at or after ``step`` (``nan`` if the run logged none that late)."""
    index = np.searchsorted(steps, step)
    return float(values[index]) if index < len(steps) else float("nan")


def fmt(estimate: tuple[float, float, float]) -> str:
    return f"{estimate[0]:.1f} [{estimate[1]:.1f}, {estimate[2]:.1f}]"


def finals(curves: dict[tuple[str, str], Curves], n_seeds: int) -> dict[tuple[str, str], tuple[float, float, float]]:
    """Final-score IQM and interval of every (label, environment) whose seeds have all finished."""
    return {key: iqm_interval(entry.scores[:, -1]) for key, entry in curves.items() if len(entry.seeds) == n_seeds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results")
    parser.add_argument("--grid", default="benchmarks/results/tune_alpha_cheetah_run_1e5/study.db")
    parser.add_argument("--chapter3", default="benchmarks/results/chapter3_ablations_1e5")
    args = parser.parse_args()
    import optuna

    results = Path(args.results)
    suite = load_suite(results / "suite.yml")
    envs, n_seeds = list(suite.envs), len(suite.seeds)
    ours = finals(load_curves(suite, results), n_seeds)
    chapter3_suite = load_suite(Path(args.chapter3) / "suite.yml")
    theirs = finals(load_curves(chapter3_suite, args.chapter3), len(chapter3_suite.seeds))
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=GRID_STUDY, storage=f"sqlite:///{args.grid}")
    grid = {alpha: iqm_interval(np.asarray(scores)) for alpha, scores in alpha_scores(study).items()}
    best_alpha = max(grid, key=lambda alpha: grid[alpha][0])

    lines = [
        "# auto_asymmetry_1e5: the claims, by the suite's verdict rules",
        "",
        f"`python benchmarks/auto_asymmetry_report.py {args.results} --grid {args.grid} --chapter3 {args.chapter3}`;",
        "rules in `zoo_configs/auto_asymmetry_1e5.yml`. Final score of a run: mean return of its last evaluation (10",
        "episodes at 1e5 steps); per environment the IQM over 3 seeds (the mean, with 3) and its 95% bootstrap interval.",
        "",
        "| environment | AQL-auto | DDPG-GN (alpha 0.5) | TD2-GN |",
        "|---|---|---|---|",
    ]
    for env in envs:
        cells = [fmt(table[(label, env)]) if (label, env) in table else "-" for table, label in
                 ((ours, "AQL-auto"), (theirs, "DDPG-GN"), (theirs, "TD2-GN"))]  # fmt: skip
        lines.append(f"| {env} | " + " | ".join(cells) + " |")
    lines += ["", "The alpha grid on cheetah-run (`" + args.grid + "`): "
              + ", ".join(f"{alpha:g}: {fmt(estimate)}" for alpha, estimate in grid.items()) + "."]  # fmt: skip

    auto_cheetah = ours.get(("AQL-auto", CHEETAH_RUN))
    if auto_cheetah is None:
        first = "not all seeds finished"
    else:
        side = interval_relation(auto_cheetah, grid[best_alpha])
        first = f"{'did not hold' if side == 'below' else 'held'} (AQL-auto {fmt(auto_cheetah)} {side} alpha {best_alpha:g}"
        first += f" {fmt(grid[best_alpha])}; the grid's alpha 0.5: {fmt(grid[0.5])})" if 0.5 in grid else ")"
    lines += ["", f"## 1. auto is at least on par with the best fixed alpha of the grid on cheetah-run: {first}"]

    rows, below, complete = [], [], True
    for env in envs:
        if ("AQL-auto", env) not in ours or ("DDPG-GN", env) not in theirs:
            rows.append(f"- {env}: not all runs finished")
            complete = False
            continue
        side = interval_relation(ours[("AQL-auto", env)], theirs[("DDPG-GN", env)])
        below.append(side == "below")
        rows.append(f"- {env}: AQL-auto {fmt(ours[('AQL-auto', env)])} {side} DDPG-GN {fmt(theirs[('DDPG-GN', env)])}")
    second = "did not hold" if any(below) else ("held" if complete else "not all runs finished")
    lines += ["", f"## 2. auto is not below alpha 0.5 (DDPG-GN) on any environment: {second}", "", *rows]

    lines += ["", "## 3. Reported, no verdict: AQL-auto against TD2-GN, and alpha over training", ""]
    for env in envs:
        if ("AQL-auto", env) in ours and ("TD2-GN", env) in theirs:
            side = interval_relation(ours[("AQL-auto", env)], theirs[("TD2-GN", env)])
            lines.append(f"- {env}: AQL-auto {side} TD2-GN")
    figure, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 3.6), squeeze=False)
    lines += [
        "",
        "| environment | seed | alpha at the first adjustment | peak alpha (step) | at 5e4 steps | final alpha | "
        "q_bias at the first adjustment | q_bias at 3e4, 5e4 steps | first step with q_bias < 0 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for axis, env in zip(axes[0], envs, strict=True):
        for run in (run for run in suite.runs() if run.env == env):
            log = results / "logs" / f"{env.replace('/', '_')}__{run.label}__seed_{run.seed}.log"
            values = logged_values(log.read_text(), "train/asymmetry") if log.exists() else []
            if not values:
                continue
            steps, alphas = np.array(values).T
            bias_steps, biases = np.array(logged_values(log.read_text(), "train/q_bias")).T
            axis.plot(steps, alphas, label=f"seed {run.seed}")
            peak = int(np.argmax(alphas))
            negative = bias_steps[biases < 0]
            lines.append(
                f"| {env} | {run.seed} | {alphas[0]:.3f} | {alphas[peak]:.3f} ({int(steps[peak])}) | "
                f"{at_step(steps, alphas, 50_000):.3f} | {alphas[-1]:.3f} (step {int(steps[-1])}) | {biases[0]:.2f} | "
                f"{at_step(bias_steps, biases, 30_000):.2f}, {at_step(bias_steps, biases, 50_000):.2f} | "
                f"{int(negative[0]) if negative.size else 'none'} |"
            )
        if env == CHEETAH_RUN:
            axis.axhline(best_alpha, color="black", linestyle=":", label=f"grid's best alpha {best_alpha:g}")
        axis.axhline(0.5, color="grey", linewidth=0.5)
        axis.set(title=env, xlabel="environment steps", ylabel="alpha (train/asymmetry)", ylim=(0, 1))
        axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(results / "alpha.png", dpi=110)
    lines += ["", "![alpha over training](alpha.png)", ""]
    (results / "claims.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
