"""A lane's training rate from a run's Monitor file: the env steps between the first and the last episode that ended
after a step (a resume's, say) over the Monitor time between them, evaluations included. The rate tables of the
result READMEs ("CrossQ's cost here" in recipe_1e5's) are these lines.

    python benchmarks/tools/lane_rate.py RUN/crossq/ENV_N/0.monitor.csv [--after STEP]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path


def episode_ends(monitor: Path) -> list[tuple[int, float]]:
    """(env step at which the episode ended, Monitor time ``t``) for each episode of a Monitor file."""
    with monitor.open() as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    ends, step = [], 0
    for row in rows:
        step += int(row["l"])
        ends.append((step, float(row["t"])))
    return ends


def lane_rate(monitor: Path, after: int = 0) -> tuple[int, int, float]:
    """The first and last episode ends after step ``after`` and the seconds between them."""
    ends = [(step, t) for step, t in episode_ends(monitor) if step > after]
    if len(ends) < 2:
        raise SystemExit(f"{monitor} has fewer than two episodes ending after step {after}: train longer first")
    (first, t0), (last, t1) = ends[0], ends[-1]
    return first, last, t1 - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("monitor", type=Path, help="a run's 0.monitor.csv")
    parser.add_argument("--after", type=int, default=0, help="count only episodes ending after this step")
    args = parser.parse_args()
    first, last, seconds = lane_rate(args.monitor, args.after)
    print(f"{args.monitor}: {first}-{last} in {seconds:.0f} s = {(last - first) / seconds:.2f} steps/s")


if __name__ == "__main__":
    main()
