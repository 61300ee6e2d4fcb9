"""Sample the resident memory of every running ``sb3-stabq bench`` zoo run from outside, with the step it has logged:
RSS over a whole run without adding a callback to it (a checkpointed run must resume with the callbacks it started
with). One CSV row per run and sample; runs that end are left, new ones joined.

    nohup python benchmarks/measure/sample_rss.py --output benchmarks/results/halfcheetah_1m/rss.csv --every 60 \
        --under benchmarks/results/halfcheetah_1m &

Columns: ``time`` (ISO), ``run`` (the run folder, from the zoo command's ``-f``), ``pid``, ``rss_mib`` (``VmRSS``),
``anon_mib`` and ``file_mib`` (its ``RssAnon`` part, the heap with the replay buffer, and ``RssFile``, mapped files
such as libtorch), ``step`` (the last ``total_timesteps`` in the run's log under the results folder's ``logs/``;
empty before the first).
"""

from __future__ import annotations

import argparse
import csv
import datetime
import re
import time
from pathlib import Path

STEP = re.compile(rb"\|\s+total_timesteps\s+\|\s+(\d+)\s+\|")


def zoo_runs() -> dict[int, Path]:
    """pid -> run folder of every ``python -m sb3_stabq.zoo train ... -f RUN`` process."""
    found = {}
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"sb3_stabq.zoo" in argv and b"train" in argv and b"-f" in argv:
            found[int(proc.name)] = Path(argv[argv.index(b"-f") + 1].decode())
    return found


def memory_mib(pid: int) -> tuple[float, float, float] | None:
    """``VmRSS``, ``RssAnon``, ``RssFile`` of ``pid`` in MiB (``None`` once it has ended)."""
    try:
        fields = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)
        return tuple(int(fields[key].split()[0]) / 1024 for key in ("VmRSS", "RssAnon", "RssFile"))  # type: ignore[return-value]
    except (OSError, KeyError):
        return None


def last_step(run: Path) -> int | None:
    """``RESULTS/runs/ENV/LABEL/seed_S`` -> the last step in ``RESULTS/logs/ENV__LABEL__seed_S.log``."""
    seed, label, env, results = run.name.removeprefix("seed_"), run.parent.name, run.parent.parent.name, run.parents[3]
    log = results / "logs" / f"{env}__{label}__seed_{seed}.log"
    try:
        with open(log, "rb") as file:
            file.seek(max(0, log.stat().st_size - 20000))
            steps = STEP.findall(file.read())
    except OSError:
        return None
    return int(steps[-1]) if steps else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output", required=True)
    parser.add_argument("--every", type=float, default=60.0, help="seconds between samples")
    parser.add_argument("--under", default=None, help="only the runs of this results folder (default: every run)")
    args = parser.parse_args()
    output = Path(args.output)
    new = not output.exists()
    with open(output, "a", newline="") as file:
        writer = csv.writer(file)
        if new:
            writer.writerow(["time", "run", "pid", "rss_mib", "anon_mib", "file_mib", "step"])
        while True:
            now = datetime.datetime.now().isoformat(timespec="seconds")
            for pid, run in sorted(zoo_runs().items()):
                if args.under is not None and not run.is_relative_to(args.under):
                    continue
                memory = memory_mib(pid)
                if memory is not None:
                    step = last_step(run)
                    writer.writerow([now, str(run), pid, *(f"{mib:.1f}" for mib in memory), "" if step is None else step])
            file.flush()
            time.sleep(args.every)


if __name__ == "__main__":
    main()
