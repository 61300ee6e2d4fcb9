"""The mean score over seeds at each evaluation of a results folder, as a markdown table (one row per task and
label), from the finished runs that ``sb3-stabq report`` reads. The result READMEs quote these rows.

    python benchmarks/curve_table.py benchmarks/results/mujoco_1e5
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_stabq.bench.aggregate import load_curves
from sb3_stabq.bench.suite import load_suite


def curve_table(results: Path) -> str:
    """One markdown row per (environment, label): the mean over seeds at each evaluation."""
    suite = load_suite(results / "suite.yml")
    curves = load_curves(suite, results)
    if not curves:
        raise SystemExit(f"{results} has no finished runs yet; run `sb3-stabq bench` first")
    timesteps = next(iter(curves.values())).timesteps
    lines = [
        "| task | algorithm | " + " | ".join(f"{t:.0e}".replace("+0", "") for t in timesteps) + " |",
        "|---|---|" + "---|" * len(timesteps),
    ]
    for env in suite.envs:
        for label in suite.labels:
            if (label, env) in curves:
                mean = curves[(label, env)].scores.mean(axis=0)
                lines.append(f"| {env} | {label} | " + " | ".join(f"{v:.0f}" for v in mean) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a results folder written by `sb3-stabq bench`")
    print(curve_table(parser.parse_args().results))
