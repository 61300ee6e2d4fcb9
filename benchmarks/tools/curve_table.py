"""The mean score over seeds at each evaluation of a results folder, as a markdown table (one row per task and
label), from the finished runs that ``sb3-stabq report`` reads; with ``--per-seed``, one row per seed instead. The
result READMEs quote these rows.

    python benchmarks/tools/curve_table.py benchmarks/results/mujoco_1e5 [--per-seed]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_stabq.bench.aggregate import load_curves
from sb3_stabq.bench.suite import load_suite


def curve_table(results: Path, per_seed: bool = False) -> str:
    """One markdown row per (environment, label): the mean over seeds at each evaluation (``per_seed``: one row per
    (environment, label, seed), that seed's score at each evaluation)."""
    suite = load_suite(results / "suite.yml")
    curves = load_curves(suite, results)
    if not curves:
        raise SystemExit(f"{results} has no finished runs yet; run `sb3-stabq bench` first")
    timesteps = next(iter(curves.values())).timesteps
    columns = ["seed"] * per_seed + [f"{t:.0e}".replace("+0", "") for t in timesteps]
    lines = [
        "| task | algorithm | " + " | ".join(columns) + " |",
        "|---|---|" + "---|" * len(columns),
    ]
    for env in suite.envs:
        for label in suite.labels:
            if (label, env) not in curves:
                continue
            entry = curves[(label, env)]
            if per_seed:
                for seed, scores in zip(entry.seeds, entry.scores, strict=True):
                    lines.append(f"| {env} | {label} | {seed} | " + " | ".join(f"{v:.1f}" for v in scores) + " |")
            else:
                lines.append(f"| {env} | {label} | " + " | ".join(f"{v:.0f}" for v in entry.scores.mean(axis=0)) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a results folder written by `sb3-stabq bench`")
    parser.add_argument("--per-seed", action="store_true", help="one row per seed instead of the mean over seeds")
    args = parser.parse_args()
    print(curve_table(args.results, args.per_seed))
