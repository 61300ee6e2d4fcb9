"""RSS growth per 1000 steps of each process in a ``sample_rss.py`` CSV: a least-squares line through ``rss_mib``
and ``anon_mib`` against ``step``, leaving out each process's first ``--skip`` steps (after a resume, the restored
buffer's pages become resident then). Prints a markdown table.

    python benchmarks/measure/rss_growth.py benchmarks/results/halfcheetah_1m/rss.csv --skip 60000 --pids 12905 12914
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("csv")
    parser.add_argument("--skip", type=int, default=60_000, help="steps left out at the start of each process")
    parser.add_argument("--pids", nargs="*", default=None, help="only these processes (default: all)")
    args = parser.parse_args()
    samples: dict[str, list[dict[str, str]]] = defaultdict(list)
    with open(args.csv) as file:
        for row in csv.DictReader(file):
            if row["step"] and (args.pids is None or row["pid"] in args.pids):
                samples[row["pid"]].append(row)
    print("| run (process) | steps | RSS growth per 1000 steps | anon growth per 1000 steps | RSS at the last sample |")
    print("|---|---|---|---|---|")
    for pid, rows in samples.items():
        steps = np.array([float(row["step"]) for row in rows])
        kept = steps > steps[0] + args.skip
        if kept.sum() < 2:
            continue
        rss = np.array([float(row["rss_mib"]) for row in rows])
        anon = np.array([float(row["anon_mib"] or "nan") for row in rows])
        rss_slope = np.polyfit(steps[kept], rss[kept], 1)[0] * 1000
        anon_slope = np.polyfit(steps[kept], anon[kept], 1)[0] * 1000 if np.isfinite(anon[kept]).all() else float("nan")
        run = "/".join(rows[0]["run"].rstrip("/").split("/")[-2:])
        print(
            f"| {run} ({pid}) | {int(steps[kept][0])}-{int(steps[-1])} | {rss_slope:.3f} MiB | {anon_slope:.3f} MiB "
            f"| {rss[-1]:.0f} MiB |"
        )


if __name__ == "__main__":
    main()
