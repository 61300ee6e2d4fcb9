"""Resident memory of TD2GN, AQL and SACLite against SB3 TD3/SAC over long runs, side by side.

Every (environment, contender) trains in a fresh subprocess with one torch thread, a 1e6 replay buffer, batch
256 and [256, 256] networks (``contenders.py``), and samples every ``--every`` steps: the resident set size
(VmRSS from /proc) and glibc's heap counters (``mallinfo2``: the heap the allocator holds, the part of it in
use, and the bytes in mmapped chunks). The report has, per environment: RSS when learning starts and at the
end, the ratio to SB3 TD3's RSS at the end, the slope of RSS over the last 20k steps (least squares, MB per
1000 steps) against TD3's, and a plot of RSS against steps.

    python benchmarks/measure/memory.py --jobs 2

runs the committed plan (``PLAN``: every contender on walker-walk, ours and SB3's on Humanoid-v4, 50k steps,
learning from 5k) into ``benchmarks/results/memory/`` and writes ``summary.md`` and ``summary.png`` there. A run whose
samples file is complete is not redone, so the same command resumes an interrupted benchmark; ``--report-only``
rewrites the report from the samples without training anything.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from contenders import ONE_THREAD, OURS, SB3, machine, make_model

from sb3_stabq.bench.runner import claim
from sb3_stabq.infra.memory import heap_mb, rss_mb

PLAN = {
    "dm_control/walker-walk-v0": [*OURS, *SB3],
    "Humanoid-v4": ["td2gn", "aql", "saclite", *SB3],
}
TARGET_RATIO = 1.2  # our RSS at the end within 1.2x of SB3 TD3's


def measure(name: str, env_id: str, steps: int, learning_starts: int, every: int, out: Path) -> None:
    """Train ``name`` on ``env_id`` for ``steps`` steps, appending a sample every ``every`` steps to ``out``."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    model = make_model(name, env_id, learning_starts)
    start = time.perf_counter()

    with out.open("w") as file:

        def sample(step: int) -> None:
            record = {"step": step, "rss": rss_mb(), **heap_mb(), "seconds": time.perf_counter() - start}
            file.write(json.dumps({key: round(value, 2) for key, value in record.items()}) + "\n")
            file.flush()

        class Sampler(BaseCallback):
            def _on_step(self) -> bool:
                if self.num_timesteps % every == 0:
                    sample(self.num_timesteps)
                return True

        sample(0)
        model.learn(steps, callback=Sampler())
        file.write(json.dumps({"done": True, "steps": steps, "seconds": round(time.perf_counter() - start, 1)}) + "\n")


def load_samples(path: Path) -> tuple[list[dict[str, float]], dict[str, Any] | None]:
    """The samples of a run and its closing record (``None`` while the run is unfinished)."""
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []
    done = records[-1] if records and records[-1].get("done") else None
    return [record for record in records if "step" in record], done


def run_path(results: Path, env_id: str, name: str) -> Path:
    return results / env_id.replace("/", "_") / f"{name}.jsonl"


def run_one(env_id: str, name: str, args: argparse.Namespace) -> str:
    """
    One run in a fresh process: skipped when its samples file is complete, left alone while another process
    holds its lock (a second benchmark on the same folder must not restart a run that is being trained).
    """
    path = run_path(args.results, env_id, name)
    _, done = load_samples(path)
    if done is not None and done["steps"] == args.steps:
        return f"{env_id} {name}: done before, skipped"
    with claim(path.with_suffix("")) as claimed:  # the lock file <contender>.lock beside the samples
        if not claimed:
            return f"{env_id} {name}: being run by another process, left alone"
        return _train(env_id, name, args, path)


def _train(env_id: str, name: str, args: argparse.Namespace, path: Path) -> str:
    command = [
        sys.executable,
        __file__,
        "--measure",
        name,
        "--env",
        env_id,
        "--steps",
        str(args.steps),
        "--learning-starts",
        str(args.learning_starts),
        "--every",
        str(args.every),
        "--out",
        str(path),
    ]
    result = subprocess.run(command, env={**os.environ, **ONE_THREAD}, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"{env_id} {name} failed:\n{result.stderr[-3000:]}")
    return f"{env_id} {name}: finished"


def slope_per_1000(samples: list[dict[str, float]], window: int, key: str = "rss") -> float:
    """Least-squares slope of ``key`` (MB per 1000 steps; RSS by default) over the last ``window`` steps."""
    import numpy as np

    last = samples[-1]["step"]
    points = [(s["step"], s[key]) for s in samples if s["step"] >= last - window]
    steps, values = np.array(points).T
    return 1000 * float(np.polyfit(steps, values, 1)[0])


def at_step(samples: list[dict[str, float]], step: int) -> dict[str, float]:
    """The first sample at or after ``step``."""
    return next(s for s in samples if s["step"] >= step)


def report(args: argparse.Namespace, plan: dict[str, list[str]]) -> str:
    """The markdown report and the PNG beside it (same name), from the samples files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    command = "python " + " ".join(["benchmarks/measure/memory.py", *sys.argv[1:]])
    lines = [
        "# Resident memory over long runs",
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {machine()}. Default glibc malloc, no allocator variable set, for every contender.",
        "",
        f"Each run: {args.steps} steps, learning from {args.learning_starts}, replay buffer 1e6, batch 256, [256, 256],"
        " one torch thread, seed 0, a fresh process per run, run two at a time. RSS = VmRSS;"
        " heap held / in use = glibc `mallinfo2` arena / uordblks (a heap held far above its use is fragmentation);"
        f" slope = least-squares fit of RSS (and of the heap in use) over the last {args.slope_window} steps,"
        " MB per 1000 steps;"
        " steps/s is only indicative (other work shared the two cores).",
        "",
        f"Targets: RSS at the end within {TARGET_RATIO}x of SB3 TD3's, slope no larger than TD3's.",
        "",
    ]
    figure, axes = plt.subplots(1, len(plan), figsize=(6.5 * len(plan), 4.5), squeeze=False)
    for axis, (env_id, names) in zip(axes[0], plan.items(), strict=True):
        runs = {name: load_samples(run_path(args.results, env_id, name)) for name in names}
        finished = {name: samples for name, (samples, done) in runs.items() if done is not None}
        lines += [f"## {env_id}", ""]
        missing = [name for name in names if name not in finished]
        if missing:
            lines += [f"Not finished yet: {', '.join(missing)}.", ""]
        baseline = finished.get("sb3-td3")
        td3_end = baseline[-1]["rss"] if baseline else None
        td3_slope = slope_per_1000(baseline, args.slope_window) if baseline else None
        lines += [
            f"| contender | RSS at step {args.learning_starts} (MB) | RSS at end (MB) | / SB3 TD3 | slope (MB/1k steps)"
            " | heap in use slope | heap held / in use at end (MB) | steps/s |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, samples in finished.items():
            end, start = samples[-1], at_step(samples, args.learning_starts)
            slope = slope_per_1000(samples, args.slope_window)
            ratio = f"{end['rss'] / td3_end:.2f}" if td3_end else "-"
            heap = f"{end['heap_held']:.0f} / {end['heap_in_use']:.0f}" if "heap_held" in end else "-"
            heap_slope = f"{slope_per_1000(samples, args.slope_window, 'heap_in_use'):.3f}" if "heap_held" in end else "-"
            speed = (end["step"] - args.learning_starts) / (end["seconds"] - start["seconds"])
            rss = f"{start['rss']:.0f} | {end['rss']:.0f} | {ratio}"
            lines.append(f"| {name} | {rss} | {slope:.2f} | {heap_slope} | {heap} | {speed:.1f} |")
            axis.plot([s["step"] for s in samples], [s["rss"] for s in samples], label=name)
        if td3_end is not None and td3_slope is not None:
            verdicts = []
            for name in (n for n in finished if n in OURS):
                ratio = finished[name][-1]["rss"] / td3_end
                slope = slope_per_1000(finished[name], args.slope_window)
                met = ratio <= TARGET_RATIO and slope <= td3_slope
                verdicts.append(
                    f"{name} {ratio:.2f}x, slope {slope:.3f} vs {td3_slope:.3f} ({'met' if met else '**missed**'})"
                )
            lines += ["", "Against the targets: " + "; ".join(verdicts) + "."]
        lines.append("")
        axis.set(title=env_id, xlabel="environment steps", ylabel="RSS (MB)")
        axis.axvline(args.learning_starts, color="grey", linestyle=":", linewidth=1)
        axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(args.output.with_suffix(".png"), dpi=110)
    lines += [f"![RSS against steps]({args.output.with_suffix('.png').name})", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="*", default=None, help="environments (default: those of PLAN)")
    parser.add_argument("--contenders", nargs="*", default=None, help="contenders on every env (default: PLAN's)")
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--learning-starts", type=int, default=5_000)
    parser.add_argument("--every", type=int, default=1_000, help="steps between samples")
    parser.add_argument("--slope-window", type=int, default=20_000, help="steps at the end for the RSS slope")
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time")
    parser.add_argument("--results", type=Path, default=Path("benchmarks/results/memory"), help="samples folder")
    parser.add_argument("--output", type=Path, default=Path("benchmarks/results/memory/summary.md"), help="markdown report")
    parser.add_argument("--report-only", action="store_true", help="write the report from the samples; train nothing")
    parser.add_argument("--measure", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--env", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        measure(args.measure, args.env, args.steps, args.learning_starts, args.every, args.out)
        return
    if args.learning_starts + args.slope_window > args.steps:
        parser.error("--steps must be at least --learning-starts + --slope-window (the slope is fitted after learning starts)")

    envs = args.envs or list(PLAN)
    plan = {env_id: args.contenders or PLAN.get(env_id, [*OURS, *SB3]) for env_id in envs}
    runs = [] if args.report_only else [(env_id, name) for env_id, names in plan.items() for name in names]
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(run_one, env_id, name, args) for env_id, name in runs]
        for future in concurrent.futures.as_completed(futures):
            print(future.result(), file=sys.stderr, flush=True)
    text = report(args, plan)
    args.output.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
