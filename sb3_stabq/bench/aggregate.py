"""Aggregate a results folder: IQM over seeds with 95% stratified-bootstrap intervals (rliable's method), per
environment and normalized across environments, as a markdown table (like thesis table 3.1) and PNG plots.

The score of a run at an evaluation is the mean return of that evaluation's deterministic episodes (the zoo's
``evaluations.npz``); its final score is the last evaluation's.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from sb3_stabq.bench.runner import ATTEMPTS, DONE_FILE, LOST_ATTEMPTS
from sb3_stabq.bench.suite import Suite, load_suite


@dataclasses.dataclass
class Curves:
    """The runs of one (label, environment): ``scores[i, t]`` of seed ``seeds[i]`` at ``timesteps[t]``."""

    seeds: list[int]
    timesteps: np.ndarray
    scores: np.ndarray
    q_timesteps: np.ndarray | None = None
    q_overestimation: np.ndarray | None = None


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% of the values (``scipy.stats.trim_mean(x, 0.25)``)."""
    from scipy import stats

    return float(stats.trim_mean(np.asarray(scores, dtype=float), 0.25, axis=None))


def iqm_interval(scores: np.ndarray, reps: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """IQM of ``scores`` (runs x tasks) and its 95% stratified-bootstrap percentile interval.

    rliable's method (Agarwal et al., 2021): each resample draws, per task, as many runs as there are, with
    replacement, and takes the IQM of all drawn scores; the interval is the 2.5th and 97.5th percentile over
    ``reps`` resamples. Written out here with its own seeded generator because rliable's ``StratifiedBootstrap``
    draws its indices from NumPy's global random state, so its intervals depend on what ran before.
    """
    from scipy import stats

    scores = np.asarray(scores, dtype=float).reshape(len(scores), -1)
    n_runs, n_tasks = scores.shape
    rows = np.random.default_rng(seed).integers(0, n_runs, size=(reps, n_runs, n_tasks))
    resampled = scores[rows, np.arange(n_tasks)]
    bootstrap = stats.trim_mean(resampled.reshape(reps, -1), 0.25, axis=1)
    low, high = np.percentile(bootstrap, [2.5, 97.5])
    return iqm(scores), float(low), float(high)


def interval_relation(first: tuple[float, float, float], second: tuple[float, float, float]) -> str:
    """How the interval of estimate ``(point, low, high)`` ``first`` lies against ``second``'s: ``"above"`` or
    ``"below"`` if wholly, else ``"overlap"`` (the suites' verdict rules)."""
    if first[1] > second[2]:
        return "above"
    return "below" if first[2] < second[1] else "overlap"


def load_curves(suite: Suite, results: str | Path) -> dict[tuple[str, str], Curves]:
    """Finished runs, cut to the evaluations every seed of a (label, environment) has."""
    curves = {}
    for label in suite.labels:
        for env in suite.envs:
            runs = [run for run in suite.runs() if run.label == label and run.env == env]
            done = [run for run in runs if (run.directory(results) / DONE_FILE).exists()]
            if not done:
                continue
            timesteps, scores, q_steps, q_over = [], [], [], []
            for run in done:
                record = json.loads((run.directory(results) / DONE_FILE).read_text())
                with np.load(run.directory(results) / record["evaluations"]) as data:
                    timesteps.append(data["timesteps"])
                    scores.append(data["results"].mean(axis=1))
                q_file = run.directory(results) / "q_overestimation.npz"
                if q_file.exists():
                    with np.load(q_file) as data:
                        q_steps.append(data["timesteps"])
                        q_over.append((data["q_start"] - data["mc_return"]).mean(axis=1))
            length = min(len(t) for t in timesteps)
            entry = Curves([run.seed for run in done], timesteps[0][:length], np.stack([s[:length] for s in scores]))
            if len(q_over) == len(done):
                q_length = min(len(t) for t in q_steps)
                entry.q_timesteps = q_steps[0][:q_length]
                entry.q_overestimation = np.stack([q[:q_length] for q in q_over])
            curves[(label, env)] = entry
    return curves


def normalize(suite: Suite, curves: dict[tuple[str, str], Curves], env: str, scores: np.ndarray) -> np.ndarray:
    """Map an environment's scores to [0, 1]: by the suite's ``score_bounds``, else by the lowest and highest
    final score of any run in that environment."""
    if env in suite.score_bounds:
        low, high = suite.score_bounds[env]
    else:
        finals = np.concatenate([c.scores[:, -1] for (_, e), c in curves.items() if e == env])
        low, high = float(finals.min()), float(finals.max())
    return (scores - low) / (high - low) if high > low else np.zeros_like(scores)


def scores_outside_bounds(suite: Suite, curves: dict[tuple[str, str], Curves]) -> dict[str, tuple[float, float]]:
    """Environments whose final scores leave the suite's ``score_bounds``: env -> (lowest, highest) final score.
    Their normalized scores leave [0, 1], so the normalized row cannot be read as a fraction of the range."""
    outside = {}
    for env, (low, high) in suite.score_bounds.items():
        finals = [c.scores[:, -1] for (_, e), c in curves.items() if e == env]
        if finals:
            values = np.concatenate(finals)
            if values.min() < low or values.max() > high:
                outside[env] = (float(values.min()), float(values.max()))
    return outside


def _cell(point: float, low: float, high: float, best: bool) -> str:
    text = f"{point:.2f} [{low:.2f}, {high:.2f}]"
    return f"**{text}**" if best else text


def final_score_table(suite: Suite, curves: dict[tuple[str, str], Curves], reps: int = 2000) -> tuple[str, dict]:
    """Markdown: one row per environment, one column per label, IQM [95% CI] of the final score; the last row
    is the normalized IQM over all (environment, seed) scores. Returns the table and the estimates."""
    labels = [label for label in suite.labels if any((label, env) in curves for env in suite.envs)]
    estimates: dict[str, dict[str, tuple[float, float, float]]] = {}
    for env in suite.envs:
        estimates[env] = {
            label: iqm_interval(curves[(label, env)].scores[:, -1], reps) for label in labels if (label, env) in curves
        }
    complete = [label for label in labels if all((label, env) in curves for env in suite.envs)]
    normalized_row = {}
    for label in complete:
        columns = [normalize(suite, curves, env, curves[(label, env)].scores[:, -1]) for env in suite.envs]
        n_seeds = min(len(column) for column in columns)
        normalized_row[label] = iqm_interval(np.stack([column[:n_seeds] for column in columns], axis=1), reps)
    rows = ["| environment | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for name, row in [*estimates.items(), ("normalized, all environments", normalized_row)]:
        best = max(row.values(), key=lambda estimate: estimate[0])[0] if row else None
        cells = [_cell(*row[label], best=row[label][0] == best) if label in row else "-" for label in labels]
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    estimates["normalized"] = normalized_row
    return "\n".join(rows), estimates


def q_overestimation_table(suite: Suite, curves: dict[tuple[str, str], Curves], reps: int = 2000) -> str | None:
    """Markdown: IQM [95% CI] over seeds of Q(s0, a0) minus the discounted return, at the last evaluation."""
    labels = [
        label for label in suite.labels if any(curves[key].q_overestimation is not None for key in curves if key[0] == label)
    ]
    if not labels:
        return None
    rows = ["| environment | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for env in suite.envs:
        cells = []
        for label in labels:
            entry = curves.get((label, env))
            if entry is None or entry.q_overestimation is None:
                cells.append("-")
            else:
                cells.append(_cell(*iqm_interval(entry.q_overestimation[:, -1], reps), best=False))
        rows.append(f"| {env} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _interval_curve(values: np.ndarray, reps: int) -> np.ndarray:
    """(3, T): IQM, low, high at every column of ``values`` (seeds x T)."""
    return np.array([iqm_interval(values[:, t], reps) for t in range(values.shape[1])]).T


def plot_curves(
    suite: Suite,
    curves: dict[tuple[str, str], Curves],
    path: Path,
    quantity: str = "score",
    reps: int = 500,
    title: str | None = None,
) -> bool:
    """Learning curves (or Q over-estimation curves) of the suite's labels: IQM over seeds with shaded 95% intervals,
    one panel per environment. Returns False when there is nothing to draw."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    envs = [env for env in suite.envs if any(
        e == env and (quantity == "score" or c.q_overestimation is not None) for (_, e), c in curves.items()
    )]  # fmt: skip
    if not envs:
        return False
    figure, axes = plt.subplots(1, len(envs), figsize=(4.5 * len(envs), 3.6), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=True):
        for label in suite.labels:
            entry = curves.get((label, env))
            if entry is None:
                continue
            x, values = (entry.timesteps, entry.scores) if quantity == "score" else (entry.q_timesteps, entry.q_overestimation)
            if values is None or x is None:
                continue
            point, low, high = _interval_curve(values, reps)
            ax.plot(x, point, label=f"{label} ({len(entry.seeds)} seeds)")
            ax.fill_between(x, low, high, alpha=0.2)
        ax.set_title(env)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("return (IQM)" if quantity == "score" else "Q(s0,a0) - MC return (IQM)")
        if quantity != "score":  # a diverging critic is orders of magnitude off: linear near 0, logarithmic beyond
            ax.axhline(0.0, color="black", linewidth=0.8)
            ax.set_yscale("symlog", linthresh=10.0)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return True


def plot_final_scores(estimates: dict, path: Path) -> None:
    """rliable interval plot of the final-score IQMs: one panel per environment and one for the normalized score."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from rliable import plot_utils

    metrics = [name for name, row in estimates.items() if row]
    labels = sorted({label for row in estimates.values() for label in row})
    labels = [label for label in labels if all(label in estimates[m] for m in metrics)]
    point = {label: np.array([estimates[m][label][0] for m in metrics]) for label in labels}
    interval = {
        label: np.array([[estimates[m][label][1] for m in metrics], [estimates[m][label][2] for m in metrics]])
        for label in labels
    }
    figure, _ = plot_utils.plot_interval_estimates(
        point,
        interval,
        metric_names=metrics,
        algorithms=labels,
        xlabel="final score (IQM, 95% CI)",
        subfigure_width=3.6,
        row_height=0.6,
        xlabel_y_coordinate=-0.45,
        max_ticks=3,
    )
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)


def wall_clock_s(attempts: Path) -> tuple[float, int]:
    """Wall seconds of the attempts in ``attempts`` (``attempts.jsonl``), and how many were killed without recording
    an end: a killed attempt counts until the next one started, which bounds it from above."""
    if not attempts.exists():
        return 0.0, 0
    lines = [json.loads(line) for line in attempts.read_text().splitlines()]
    starts = [line["started"] for line in lines if "started" in line]
    ended = {line["ended"]: line["wall_s"] for line in lines if "ended" in line}
    total, killed = 0.0, 0
    for index, start in enumerate(starts):
        if start in ended:
            total += ended[start]
        elif index + 1 < len(starts):
            gap = datetime.datetime.fromisoformat(starts[index + 1]) - datetime.datetime.fromisoformat(start)
            total, killed = total + gap.total_seconds(), killed + 1
    return total, killed


def run_threads(record: dict[str, Any]) -> int:
    """The torch threads a finished run trained with: the ``--num-threads`` of its recorded command (1 before runs
    recorded their command)."""
    command = record.get("command", [])
    return int(command[command.index("--num-threads") + 1]) if "--num-threads" in command else 1


def run_wall_s(run_dir: Path, record: dict[str, Any]) -> tuple[float, int]:
    """A finished run's wall seconds (its attempts', else its record's) and how many of its attempts were killed."""
    wall_s, killed = wall_clock_s(run_dir / ATTEMPTS)
    return wall_s or record.get("wall_s", 0.0), killed


def core_hours(run_dir: Path) -> float | None:
    """A finished run's core-hours: its wall-clock times its torch threads (``None``: the run has not finished)."""
    path = run_dir / DONE_FILE
    if not path.exists():
        return None
    record = json.loads(path.read_text())
    return run_wall_s(run_dir, record)[0] / 3600 * run_threads(record)


def runs_table(suite: Suite, results: Path) -> str:
    """Markdown: every finished run's final score, wall-clock (the sum of its attempts' times in ``attempts.jsonl``),
    core-hours (the wall-clock times the run's torch threads: one core each), attempts, peak resident memory (the
    highest ``ru_maxrss`` an attempt recorded) and the commits of the package that trained it."""
    header = "| label | environment | seed | final score | wall-clock | core-hours | attempts | peak RSS | commits |"
    rows = [header, "|---" * 9 + "|"]
    for run in suite.runs():
        path = run.directory(results) / DONE_FILE
        if not path.exists():
            continue
        record = json.loads(path.read_text())
        wall_s, killed = run_wall_s(run.directory(results), record)
        lost_s, _ = wall_clock_s(run.directory(results) / LOST_ATTEMPTS)
        hours = wall_s / 3600
        wall = f"{hours:.2f} h"
        wall += f" (at most: {killed} killed, counted until the next start)" if killed else ""
        wall += f"; before them {lost_s / 3600:.2f} h lost with the checkpoints" if lost_s else ""
        reused = record.get("reused_from", {})
        commits = ", ".join(commit[:7] for commit in record.get("commits", [])) or "not recorded"
        commits += " (dirty)" if record.get("dirty") else ""
        commits += f"; reused from {Path(reused['results']).name}" if reused else ""
        commits += f", whose record came in {reused['committed_in'][:7]}" if reused.get("committed_in") else ""
        rss = f"{record['max_rss_mib']} MiB" if record.get("max_rss_mib") else "-"
        final = f"{record['final_score']:.1f}" if "final_score" in record else "-"
        rows.append(
            f"| {run.label} | {run.env} | {run.seed} | {final} | {wall} | {hours * run_threads(record):.2f} |"
            f" {record.get('attempts', '-')} | {rss} | {commits} |"
        )
    return "\n".join(rows)


def write_report(results: str | Path, reps: int = 2000) -> Path:
    """``summary.md``, ``learning_curves.png``, ``final_scores.png`` and (with the diagnostic)
    ``q_overestimation.png`` in the results folder, from its finished runs."""
    results = Path(results)
    suite = load_suite(results / "suite.yml")
    curves = load_curves(suite, results)
    if not curves:
        raise FileNotFoundError(f"{results} has no finished runs yet; run `sb3-stabq bench` first")
    table, estimates = final_score_table(suite, curves, reps)
    n_done = sum(len(c.seeds) for c in curves.values())
    n_runs = len(suite.runs())
    lines = [
        f"# {suite.name}: results",
        "",
        f"Budget: {suite.n_timesteps} environment steps per run, evaluated every {suite.eval_freq} steps on "
        f"{suite.eval_episodes} deterministic episodes; seeds {suite.seeds}. Finished runs: {n_done} of {n_runs}.",
        "",
        "## Final score: IQM over seeds [95% stratified-bootstrap CI]",
        "",
        "Score = mean return of the last evaluation's episodes. Normalized row: per environment "
        + ("by the suite's `score_bounds`" if suite.score_bounds else "")
        + ("; otherwise " if suite.score_bounds else "")
        + "(s - lowest) / (highest - lowest) over all runs' final scores there, then the IQM over all "
        "(environment, seed) pairs. Bold: highest IQM in the row.",
        "",
        table,
        "",
    ]
    for env, (lowest, highest) in scores_outside_bounds(suite, curves).items():
        low, high = suite.score_bounds[env]
        warning = (
            f"**Warning: the final scores on {env} ({lowest:.4g} to {highest:.4g}) leave the suite's score_bounds "
            f"[{low:g}, {high:g}]**: their normalized scores leave [0, 1], and the normalized row is not a fraction of "
            "the range. Give the suite bounds that contain every possible score (e.g. the worst and best returns)."
        )
        warnings.warn(warning.replace("**", ""), RuntimeWarning, stacklevel=2)
        lines += [warning, ""]
    if plot_curves(suite, curves, results / "learning_curves.png", "score"):
        lines += ["![learning curves](learning_curves.png)", ""]
    plot_final_scores(estimates, results / "final_scores.png")
    lines += ["![final scores](final_scores.png)", ""]
    q_table = q_overestimation_table(suite, curves, reps)
    if q_table is not None:
        lines += ["## Q over-estimation at the last evaluation: IQM over seeds [95% CI]", "",
                  "Q(s0, a0) (mean of the critic ensemble) minus the discounted return of the deterministic episode "
                  "from s0 (thesis fig. 3.2), averaged over the diagnostic's episodes.", "", q_table, ""]  # fmt: skip
        plot_curves(suite, curves, results / "q_overestimation.png", "q")
        lines += ["![Q over-estimation](q_overestimation.png)", ""]
    lines += ["## Runs", "", runs_table(suite, results), ""]
    machine = results / "machine.json"
    commands = results / "commands.txt"
    lines += ["## How these were produced", ""]
    if commands.exists():
        lines += ["Commands (`commands.txt`):", "", "```", commands.read_text().strip(), "```", ""]
    if machine.exists():
        for host, description in json.loads(machine.read_text()).items():
            lines += [f"Machine `{host}` (`machine.json`): " + ", ".join(f"{k} {v}" for k, v in description.items()), ""]
    lines += [
        "Raw evaluation logs: `runs/ENV/LABEL/seed_S/ALGO/ENV_1/evaluations.npz` (the zoo's EvalCallback), "
        "`q_overestimation.npz` beside them when the suite has the diagnostic; the zoo's output in `logs/`.",
        "",
    ]
    summary = results / "summary.md"
    summary.write_text("\n".join(lines))
    return summary
