"""Apply a suite's claims and figures (:mod:`sb3_stabq.bench.verdicts`) to its results folder: ``claims.md``, each
claim's verdict with the numbers it rests on, and the figures, written by ``sb3-stabq report``.

Only a (label, environment) whose seeds have all finished enters a verdict; the others are named as left out.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np

from sb3_stabq.bench.aggregate import Curves, core_hours, interval_relation, iqm_interval, load_curves, plot_curves
from sb3_stabq.bench.suite import Suite, load_suite
from sb3_stabq.bench.verdicts import HELD, INCOMPLETE, REFUTED, UNDECIDED, Claim, Figure, Operand, over_envs

Estimate = tuple[float, float, float]
LOG_ROW = re.compile(r"^\|\s*(\S+)\s*\|\s*(\S*)\s*\|$")


def fmt(estimate: Estimate) -> str:
    return f"{estimate[0]:.1f} [{estimate[1]:.1f}, {estimate[2]:.1f}]"


def retains_positive_returns(scores: np.ndarray) -> bool:
    """Thesis fig. 3.5: the run has a positive mean return, and every evaluation from the first positive one on is."""
    positive = np.flatnonzero(scores > 0)
    return positive.size > 0 and bool((scores[positive[0] :] > 0).all())


def logged_values(log: str, key: str) -> list[tuple[int, float]]:
    """``(time/total_timesteps, key)`` of every SB3 log table in ``log`` that has both (``key`` as ``section/name``),
    sorted by step, the last table of a step kept (a resumed run repeats the steps after its checkpoint)."""
    found: dict[int, float] = {}
    section, table = "", dict[str, str]()
    for line in log.splitlines():
        match = LOG_ROW.match(line.strip())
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


def _complete(suite: Suite, results: Path) -> dict[tuple[str, str], Curves]:
    return {key: entry for key, entry in load_curves(suite, results).items() if len(entry.seeds) == len(suite.seeds)}


class Evidence:
    """The estimates a claim compares: this folder's finished runs, other results folders beside it, tune-alpha
    studies beside it, and fixed numbers."""

    def __init__(self, suite: Suite, results: Path) -> None:
        self.suite, self.results = suite, results
        self.curves = _complete(suite, results)
        self._others: dict[str, dict[tuple[str, str], Curves]] = {}
        self._grids: dict[tuple[str, str], dict[float, Estimate]] = {}

    def curves_of(self, operand: Operand) -> dict[tuple[str, str], Curves]:
        if operand.suite is None:
            return self.curves
        if operand.suite not in self._others:
            folder = self.results.parent / operand.suite
            self._others[operand.suite] = _complete(load_suite(folder / "suite.yml"), folder)
        return self._others[operand.suite]

    def grid(self, operand: Operand) -> dict[float, Estimate]:
        """alpha -> the final-score estimate of the grid's runs at that alpha."""
        assert operand.grid is not None and operand.study is not None
        key = (operand.grid, operand.study)
        if key not in self._grids:
            import optuna

            from sb3_stabq.bench.tune_alpha import alpha_scores

            optuna.logging.set_verbosity(optuna.logging.WARNING)
            study = optuna.load_study(study_name=operand.study, storage=f"sqlite:///{self.results.parent / operand.grid}")
            self._grids[key] = {alpha: iqm_interval(np.asarray(s)) for alpha, s in alpha_scores(study).items()}
        return self._grids[key]

    def _grid_alpha(self, operand: Operand) -> float:
        grid = self.grid(operand)
        return max(grid, key=lambda alpha: grid[alpha][0]) if operand.alpha == "best" else float(operand.alpha)

    def scores(self, operand: Operand, env: str) -> np.ndarray | None:
        """The seeds' scores of a label operand on ``env`` at its evaluation (``None``: not all finished)."""
        entry = self.curves_of(operand).get((str(operand.label), env))
        if entry is None:
            return None
        if operand.at == "final":
            return entry.scores[:, -1]
        if operand.at == "first":
            return entry.scores[:, 0]
        index = np.flatnonzero(entry.timesteps == operand.at)
        return entry.scores[:, index[0]] if index.size else None

    def estimate(self, operand: Operand, env: str) -> Estimate | None:
        if operand.value is not None:
            low, high = operand.interval or (operand.value, operand.value)
            return operand.value, low, high
        if operand.grid is not None:
            return self.grid(operand).get(self._grid_alpha(operand))
        scores = self.scores(operand, env)
        if scores is None:
            return None
        estimate = iqm_interval(scores)
        return (estimate[0],) * 3 if operand.point else estimate

    def name(self, operand: Operand, env: str) -> str:
        if operand.name is not None:
            return operand.name
        if operand.grid is not None:
            return f"alpha {self._grid_alpha(operand):g} of the grid"
        text = str(operand.label) + (f" ({operand.suite})" if operand.suite else "") + ("'s IQM" if operand.point else "")
        if operand.at == "first":
            entry = self.curves_of(operand).get((str(operand.label), env))
            text += " at its first evaluation" + (f" ({int(entry.timesteps[0])} steps)" if entry is not None else "")
        elif operand.at != "final":
            text += f" at {operand.at} steps"
        return text


@dataclasses.dataclass
class ClaimResult:
    """A claim's verdict (``None``: reported without one) and the lines that show it, one per environment or label."""

    claim: Claim
    verdict: str | None
    rows: list[str]
    env_verdicts: dict[str, str | None] = dataclasses.field(default_factory=dict)


def _relation_text(evidence: Evidence, first: Operand, second: Operand, env: str) -> tuple[str, bool, str] | None:
    """How the first's interval lies against the second's, whether its IQM is the higher, and the line that says so."""
    a, b = evidence.estimate(first, env), evidence.estimate(second, env)
    if a is None or b is None:
        return None
    relation = interval_relation(a, b)
    return relation, a[0] > b[0], f"{evidence.name(first, env)} {fmt(a)} {relation} {evidence.name(second, env)} {fmt(b)}"


def compare(claim: Claim, evidence: Evidence) -> ClaimResult:
    """Per environment, the relation of the two operands' intervals and its verdict; then ``over_envs``."""
    first, second = claim.operands
    rows, verdicts, complete = [], {}, True
    for env in claim.envs or evidence.suite.envs:
        found = _relation_text(evidence, first, second, env)
        if found is None:
            rows.append(f"- {env}: not all runs finished")
            complete = False
            continue
        relation, higher, text = found
        verdicts[env] = claim.verdict(env, relation, higher)
        text += f": {verdicts[env]}" if verdicts[env] else ""
        for a, b in claim.beside:
            beside = _relation_text(evidence, a, b, env)
            text += f"; beside it, {beside[2]}" if beside else ""
        rows.append(f"- {env}: {text}")
    return ClaimResult(claim, over_envs(claim.over_envs, list(verdicts.values()), complete), rows, verdicts)


def _runs_retaining(claim: Claim, evidence: Evidence, label: str) -> list[bool] | None:
    entries = [evidence.curves.get((label, env)) for env in claim.envs or evidence.suite.envs_of(label)]
    if any(entry is None for entry in entries):
        return None
    return [retains_positive_returns(scores) for entry in entries if entry is not None for scores in entry.scores]


def retains_positive(claim: Claim, evidence: Evidence) -> ClaimResult:
    """Held if every run of the labels retains positive returns (thesis fig. 3.5)."""
    rows, kept_all = [], True
    for label in claim.labels:
        kept = _runs_retaining(claim, evidence, label)
        if kept is None:
            return ClaimResult(claim, f"not all {label} runs finished", [f"- {label}: not all runs finished"])
        rows.append(f"- {label}: {sum(kept)} of {len(kept)} runs retain positive returns")
        kept_all &= all(kept)
    return ClaimResult(claim, HELD if kept_all else REFUTED, rows)


def each_fails_to_retain(claim: Claim, evidence: Evidence) -> ClaimResult:
    """Held if each label has a run that does not retain positive returns, did not hold if none has."""
    rows, failing = [], []
    for label in claim.labels:
        kept = _runs_retaining(claim, evidence, label)
        if kept is None:
            return ClaimResult(claim, f"not all {label} runs finished", [f"- {label}: not all runs finished"])
        failing.append(not all(kept))
        rows.append(f"- {label}: {len(kept) - sum(kept)} of {len(kept)} runs do not retain positive returns")
    verdict = HELD if all(failing) else REFUTED if not any(failing) else f"{UNDECIDED} (some fail to, some not)"
    return ClaimResult(claim, verdict, rows)


def lowest_spread(claim: Claim, evidence: Evidence) -> ClaimResult:
    """Held if the label's standard deviation of final scores over seeds (ddof 1) is below each other label's in at
    least ``at_least`` environments."""
    rows, wins, complete = [], 0, True
    for env in claim.envs or evidence.suite.envs:
        keys = [(label, env) for label in (*claim.labels, *claim.against)]
        if not all(key in evidence.curves for key in keys):
            rows.append(f"- {env}: not all runs finished")
            complete = False
            continue
        spread = {label: float(np.std(evidence.curves[(label, e)].scores[:, -1], ddof=1)) for label, e in keys}
        lowest = all(spread[claim.labels[0]] < spread[label] for label in claim.against)
        wins += lowest
        rows.append(f"- {env}: " + ", ".join(f"{k} {v:.1f}" for k, v in spread.items()) + (": lowest" if lowest else ""))
    verdict = (HELD if wins >= claim.at_least else REFUTED) if complete else INCOMPLETE
    return ClaimResult(claim, verdict, [*rows, f"- lowest in {wins} environments, at least {claim.at_least} needed"])


RULES = {
    "compare": compare,
    "retains_positive": retains_positive,
    "each_fails_to_retain": each_fails_to_retain,
    "lowest_spread": lowest_spread,
}


def evaluate(evidence: Evidence) -> list[ClaimResult]:
    """Every claim of the evidence's suite on its runs (a claim with ``verdicts: none`` is reported without one)."""
    results = [RULES[claim.kind](claim, evidence) for claim in evidence.suite.claims]
    return [dataclasses.replace(r, verdict=None) if r.claim.verdicts is None else r for r in results]


def _seed_panels(figure_spec: Figure, suite: Suite, curves: dict[tuple[str, str], Curves], path: Path) -> None:
    """Thesis fig. 3.5's view: every seed's own curve, a row per label and a column per environment."""
    from matplotlib import pyplot as plt

    labels, envs = figure_spec.labels, suite.envs
    figure, axes = plt.subplots(len(labels), len(envs), figsize=(4.5 * len(envs), 2.6 * len(labels)), squeeze=False)
    for row, label in enumerate(labels):
        for column, env in enumerate(envs):
            axis = axes[row][column]
            entry = curves.get((label, env))
            if entry is not None:
                for seed, scores in zip(entry.seeds, entry.scores, strict=True):
                    axis.plot(entry.timesteps, scores, label=f"seed {seed}")
            for value in (0.0, *figure_spec.hlines):
                axis.axhline(value, color="grey", linewidth=0.5)
            axis.set_title(f"{label}, {env}", fontsize=8)
    if figure_spec.title:
        figure.suptitle(figure_spec.title)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _at(steps: np.ndarray, values: np.ndarray, step: int) -> float:
    index = np.searchsorted(steps, step)
    return float(values[index]) if index < len(steps) else float("nan")


def _logged_panels(figure_spec: Figure, suite: Suite, results: Path, path: Path) -> list[str]:
    """A logged value over training per run, one panel per environment; returns a table of it (first, peak, at the
    figure's steps, last) and of the ``table`` keys (first, at the steps, first step below 0) per run."""
    from matplotlib import pyplot as plt

    key = str(figure_spec.key)
    at = ", ".join(f"{step:g}" for step in figure_spec.at)
    header = f"| environment | label | seed | {key}: first | peak (step) | at {at} | last (step) |"
    for extra in figure_spec.table:
        header += f" {extra}: first | at {at} | first step below 0 |"
    lines = [header, "|" + "---|" * (header.count("|") - 1)]
    figure, axes = plt.subplots(1, len(suite.envs), figsize=(5 * len(suite.envs), 3.6), squeeze=False)
    for axis, env in zip(axes[0], suite.envs, strict=True):
        for run in (run for run in suite.runs(list(figure_spec.labels)) if run.env == env):
            log = results / "logs" / f"{env.replace('/', '_')}__{run.label}__seed_{run.seed}.log"
            text = log.read_text() if log.exists() else ""
            values = logged_values(text, key)
            if not values:
                continue
            steps, series = np.array(values).T
            axis.plot(steps, series, label=f"{run.label} seed {run.seed}")
            peak = int(np.argmax(series))
            cells = [f"{series[0]:.3f}", f"{series[peak]:.3f} ({int(steps[peak])})",
                     ", ".join(f"{_at(steps, series, s):.3f}" for s in figure_spec.at),
                     f"{series[-1]:.3f} ({int(steps[-1])})"]  # fmt: skip
            for extra in figure_spec.table:
                extra_steps, extra_values = np.array(logged_values(text, extra) or [(0, np.nan)]).T
                negative = extra_steps[extra_values < 0]
                at_steps = ", ".join(f"{_at(extra_steps, extra_values, s):.2f}" for s in figure_spec.at)
                cells += [f"{extra_values[0]:.2f}", at_steps, str(int(negative[0])) if negative.size else "none"]
            lines.append(f"| {env} | {run.label} | {run.seed} | " + " | ".join(cells) + " |")
        for value in figure_spec.hlines:
            axis.axhline(value, color="grey", linewidth=0.5)
        axis.set(title=env, xlabel="environment steps", ylabel=key)
        if figure_spec.ylim:
            axis.set_ylim(*figure_spec.ylim)
        axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return lines


def _two_and_five(value: float, _: Any) -> str:
    """A log axis' minor tick label: 0.2, 0.5, 2, 5, 20, ...; the others unlabelled."""
    leading = round(value / 10 ** np.floor(np.log10(value)))
    return f"{value:g}" if leading in (2, 5) else ""


def _cost_panels(figure_spec: Figure, evidence: Evidence, path: Path) -> list[str]:
    """What a user buys with compute: each finished run's final score against its core-hours (log scale), one panel per
    environment, a colour per label (this suite's, then ``other_suites``'); returns a table of each label's final IQM
    [interval] and its core-hours per run (median, range)."""
    from matplotlib import pyplot as plt
    from matplotlib import ticker

    sides = [(None, label) for label in figure_spec.labels] + list(figure_spec.other_suites)
    lines = ["| environment | label | final score, IQM [95% interval] | core-hours per run: median [min, max] |",
             "|---|---|---|---|"]  # fmt: skip
    envs = evidence.suite.envs
    figure, axes = plt.subplots(1, len(envs), figsize=(4.5 * len(envs), 3.6), squeeze=False)
    for axis, env in zip(axes[0], envs, strict=True):
        for index, (suite_name, label) in enumerate(sides):
            operand = Operand(label=label, suite=suite_name)
            entry = evidence.curves_of(operand).get((label, env))
            if entry is None:
                continue
            folder = evidence.results if suite_name is None else evidence.results.parent / suite_name
            runs = {run.seed: run for run in load_suite(folder / "suite.yml").runs([label]) if run.env == env}
            hours = np.array([core_hours(runs[seed].directory(folder)) or np.nan for seed in entry.seeds])
            name = label if suite_name is None else f"{label} ({suite_name})"
            axis.scatter(hours, entry.scores[:, -1], color=f"C{index}", label=name, s=18)
            lines.append(
                f"| {env} | {name} | {fmt(iqm_interval(entry.scores[:, -1]))} | {np.nanmedian(hours):.2f}"
                f" [{np.nanmin(hours):.2f}, {np.nanmax(hours):.2f}] |"
            )
        axis.set(title=env, xlabel="core-hours per run", ylabel="final score", xscale="log")
        # plain numbers, and of the minor ticks only 2x and 5x (a range within a decade labels every one, overlapping)
        axis.xaxis.set_major_formatter(ticker.FuncFormatter(lambda value, _: f"{value:g}"))
        axis.xaxis.set_minor_formatter(ticker.FuncFormatter(_two_and_five))
        axis.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    if figure_spec.title:
        figure.suptitle(figure_spec.title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return lines


def draw(evidence: Evidence, out: Path) -> list[str]:
    """The suite's figures, into ``out``; returns their markdown (with the tables of ``logged`` and ``cost`` figures)."""
    suite, results, curves = evidence.suite, evidence.results, evidence.curves
    import matplotlib

    matplotlib.use("Agg")
    lines = []
    for figure_spec in suite.figures:
        path = out / figure_spec.file
        if figure_spec.kind == "curves":
            subset = dataclasses.replace(suite, algorithms={label: suite.algorithms[label] for label in figure_spec.labels})
            plot_curves(subset, curves, path, title=figure_spec.title)
        elif figure_spec.kind == "seeds":
            _seed_panels(figure_spec, suite, curves, path)
        elif figure_spec.kind == "cost":
            lines += ["", *_cost_panels(figure_spec, evidence, path)]
        else:
            lines += ["", *_logged_panels(figure_spec, suite, results, path)]
        lines += ["", f"![{figure_spec.title or figure_spec.file}]({figure_spec.file})"]
    return lines


def write_claims(results: str | Path, out: str | Path | None = None) -> Path | None:
    """``claims.md`` and the figures of the suite in ``results`` (into ``out``, default the folder itself); ``None``
    when the suite has neither claims nor figures."""
    results = Path(results)
    out = Path(out) if out is not None else results
    suite = load_suite(results / "suite.yml")
    if not suite.claims and not suite.figures:
        return None
    evidence = Evidence(suite, results)
    curves = evidence.curves
    missing = [f"{label} on {env}" for label in suite.labels for env in suite.envs_of(label) if (label, env) not in curves]
    labels = suite.labels
    lines = [
        f"# {suite.name}: the claims, by the suite's verdict rules",
        "",
        f"`sb3-stabq report {results}`: the rules are the `claims` of `suite.yml` (the suite's file in `zoo_configs/`).",
        f"Final score of a run: the mean return of its last evaluation ({suite.eval_episodes} episodes at "
        f"{suite.n_timesteps} steps); per (label, environment) the IQM over the {len(suite.seeds)} seeds and its 95%",
        "stratified-bootstrap interval. An interval is above or below another when it lies wholly above or below it.",
        "",
        "Not all seeds finished (left out): " + (", ".join(missing) if missing else "none") + ".",
        "",
        "| environment | " + " | ".join(labels) + " |",
        "|---|" + "---|" * len(labels),
    ]
    for env in suite.envs:
        cells = [fmt(iqm_interval(curves[(label, env)].scores[:, -1])) if (label, env) in curves else "-" for label in labels]
        lines.append(f"| {env} | " + " | ".join(cells) + " |")
    grids = {(side.grid, side.study): side for claim in suite.claims for side in claim.operands if side.grid is not None}
    for (grid, _), operand in grids.items():
        estimates = evidence.grid(operand)
        lines += ["", f"The alpha grid of `{grid}`: " + ", ".join(f"{a:g}: {fmt(e)}" for a, e in estimates.items()) + "."]
    for result in evaluate(evidence):
        heading = f"## {result.claim.title}" + (f": {result.verdict}" if result.verdict else "")
        lines += ["", heading, "", *result.rows]
    lines += draw(evidence, out)
    path = out / "claims.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def verdicts(results: str | Path) -> dict[str, Any]:
    """title -> (the claim's verdict, {environment: verdict}) of the suite in ``results``: what ``claims.md`` states."""
    evidence = Evidence(load_suite(Path(results) / "suite.yml"), Path(results))
    return {result.claim.title: (result.verdict, result.env_verdicts) for result in evaluate(evidence)}
