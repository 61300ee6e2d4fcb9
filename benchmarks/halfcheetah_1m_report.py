"""The report of ``zoo_configs/halfcheetah_1m.yml`` (issue 22): final IQMs with their intervals against thesis table
3.1 and the RL Zoo's TD3, the verdicts by the suite's rules, learning curves with the references marked, wall-clock
and peak memory per run.

    python benchmarks/halfcheetah_1m_report.py benchmarks/results/halfcheetah_1m

Unfinished runs are shown in the curves (dashed, up to their last evaluation) and left out of the verdicts.
"""

from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sb3_stabq.bench.aggregate import iqm_interval
from sb3_stabq.bench.runner import ATTEMPTS, DONE_FILE, LOST_ATTEMPTS, evaluations_file
from sb3_stabq.bench.suite import load_suite

THESIS = (10300.0, 145.0)  # table 3.1, AQL alpha 0.5 on HalfCheetah-v4: IQM, standard error (12 seeds)
ZOO_TD3 = 9655.666  # RL Zoo benchmark.md, td3 HalfCheetah-v3, 1M steps (one agent)
MUJOCO_1E5 = {"TD2GN": (5039, 4715, 5232), "TD3": (5586, 5434, 5682)}  # mujoco_1e5's final IQMs at 1e5 steps


def verdict_table_3_1(low: float, high: float) -> str:
    lower, upper = THESIS[0] - 2 * THESIS[1], THESIS[0] + 2 * THESIS[1]
    if high < lower:
        return "did not hold"
    return "held (above the thesis)" if low > upper else "held"


def verdict_td3(low: float, high: float) -> str:
    return "did not hold" if high < ZOO_TD3 else "held"


def wall_clock_s(attempts: Path) -> tuple[float, int]:
    """Wall seconds of every attempt in ``attempts`` (``attempts.jsonl``) and how many were killed without recording
    an end: a killed attempt counts until the next one started, which bounds it from above (the next starts after it
    died)."""
    if not attempts.exists():
        return 0.0, 0
    lines = [json.loads(line) for line in attempts.read_text().splitlines()]
    starts = [datetime.datetime.fromisoformat(line["started"]) for line in lines if "started" in line]
    ended = {line["ended"]: line["wall_s"] for line in lines if "ended" in line}
    total, killed = 0.0, 0
    for index, start in enumerate(starts):
        if start.isoformat(timespec="seconds") in ended:
            total += ended[start.isoformat(timespec="seconds")]
        elif index + 1 < len(starts):
            total, killed = total + (starts[index + 1] - start).total_seconds(), killed + 1
    return total, killed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results")
    args = parser.parse_args()
    results = Path(args.results)
    suite = load_suite(results / "suite.yml")
    figure, axis = plt.subplots(figsize=(8, 5))
    rows, finals = [], {}
    for label in suite.labels:
        scores_at_1e5, final_scores = [], []
        for run in (run for run in suite.runs() if run.label == label):
            run_dir = run.directory(results)
            path = evaluations_file(run_dir)
            if path is None:
                continue
            with np.load(path) as data:
                timesteps, scores = data["timesteps"], data["results"].mean(axis=1)
            done = (run_dir / DONE_FILE).exists()
            axis.plot(timesteps, scores, linestyle="-" if done else "--", label=f"{label} seed {run.seed}")
            if 100_000 in timesteps:
                scores_at_1e5.append(float(scores[list(timesteps).index(100_000)]))
            if done:
                record = json.loads((run_dir / DONE_FILE).read_text())
                final_scores.append(record["final_score"])
                wall_s, killed = wall_clock_s(run_dir / ATTEMPTS)
                bound = f", at most: {killed} killed, counted until the next start" if killed else ""
                lost_s, _ = wall_clock_s(run_dir / LOST_ATTEMPTS)
                lost = f"; before them {lost_s / 3600:.2f} h lost with the checkpoints" if lost_s else ""
                rows.append(
                    f"| {label} | {run.seed} | {record['final_score']:.0f} | {wall_s / 3600:.2f} h in "
                    f"{record['attempts']} attempts{bound}{lost} | {record['max_rss_mib']} MiB |"
                )
            else:
                rows.append(f"| {label} | {run.seed} | unfinished: {int(timesteps[-1])} steps evaluated | | |")
        finals[label] = (final_scores, scores_at_1e5)
    lower, upper = THESIS[0] - 2 * THESIS[1], THESIS[0] + 2 * THESIS[1]
    axis.axhspan(lower, upper, color="tab:green", alpha=0.2, label="thesis table 3.1, AQL 0.5: 10300 +- 2 s.e.")
    axis.axhline(ZOO_TD3, color="black", linestyle=":", label="RL Zoo TD3 (HalfCheetah-v3, one agent): 9656")
    axis.set(xlabel="environment steps", ylabel="mean return of 10 evaluation episodes", title="HalfCheetah-v4, 1M steps")
    axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(results / "curves.png", dpi=120)
    lines = [
        "# halfcheetah_1m: report",
        "",
        f"`python benchmarks/halfcheetah_1m_report.py {args.results}`; verdict rules in `zoo_configs/halfcheetah_1m.yml`.",
        "",
        "| label | finished seeds | final IQM [95% interval] | at 1e5 steps: IQM | verdict |",
        "|---|---|---|---|---|",
    ]
    for label, (final_scores, scores_at_1e5) in finals.items():
        at_1e5 = f"{iqm_interval(np.array(scores_at_1e5))[0]:.0f}" if scores_at_1e5 else "-"
        if len(final_scores) == len(suite.seeds):
            point, low, high = iqm_interval(np.array(final_scores))
            rule = verdict_table_3_1 if label.startswith("AQL") else verdict_td3
            cells = f"{point:.0f} [{low:.0f}, {high:.0f}] | {at_1e5} | {rule(low, high)}"
        else:
            cells = f"- | {at_1e5} | not all seeds finished"
        lines.append(f"| {label} | {len(final_scores)} of {len(suite.seeds)} | {cells} |")
    lines += [
        "",
        f"References: thesis table 3.1 {THESIS[0]:.0f} +- {THESIS[1]:.0f} (s.e.; +- 2 s.e. = [{lower:.0f}, {upper:.0f}]); "
        f"RL Zoo TD3 {ZOO_TD3:.0f}; at 1e5 steps in `mujoco_1e5`: TD2GN {MUJOCO_1E5['TD2GN']}, TD3 {MUJOCO_1E5['TD3']}.",
        "",
        "![learning curves](curves.png)",
        "",
        "| label | seed | final score | wall-clock | peak RSS |",
        "|---|---|---|---|---|",
        *rows,
        "",
        "Wall-clock: the sum of the attempts' times (`attempts.jsonl`); time lost with the checkpoints: the attempts",
        "before a start from step 0 (`attempts_lost.jsonl`), whose checkpoints a new checkout did not have. Peak RSS:",
        "the highest `ru_maxrss` of the attempts that recorded one (`os.wait4`); attempts stopped by the runner before",
        "commit 488533f recorded none.",
        "",
    ]
    (results / "report.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
