"""The ``sb3-stabq`` command.

``sb3-stabq demo`` trains an agent briefly and prints its evaluated return; ``sb3-stabq bench SUITE.yml`` runs a
benchmark suite (``zoo_configs/``) as RL Zoo training runs and writes its report; ``sb3-stabq report RESULTS``
rewrites the report of a results folder; ``sb3-stabq tune-alpha`` runs (or reports) an Optuna study of the
asymmetry alone, several seeds per trial (``sb3_stabq.bench.tune_alpha``); ``sb3-stabq repack-checkpoints PATH``
rewrites the checkpoints under PATH whose replay-buffer chunks were written in full (``CheckpointStore.repack``).
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ALGORITHMS = ("td2gn", "aql", "saclite")


def demo(algo: str, env_id: str, timesteps: int, seed: int, learning_starts: int, asymmetry: float | None) -> float:
    """Train ``algo`` on ``env_id`` for ``timesteps`` steps with a progress bar, then evaluate 10 episodes."""
    import torch as th
    from stable_baselines3.common.evaluation import evaluate_policy

    from sb3_stabq import AQL, TD2GN, SACLite

    th.set_num_threads(1)
    common: dict[str, Any] = {"learning_starts": learning_starts, "seed": seed}
    model: TD2GN | SACLite
    if algo == "aql":
        model = AQL("MlpPolicy", env_id, asymmetry=0.6 if asymmetry is None else asymmetry, **common)
    elif algo == "saclite":
        model = SACLite("MlpPolicy", env_id, asymmetry=0.5 if asymmetry is None else asymmetry, **common)
    else:
        model = TD2GN("MlpPolicy", env_id, asymmetry=0.5 if asymmetry is None else asymmetry, **common)
    print(f"Training {type(model).__name__} on {env_id}")
    model.learn(timesteps, progress_bar=True)
    mean_return, std_return = evaluate_policy(model, model.get_env(), n_eval_episodes=10)  # type: ignore[arg-type]
    print(
        f"{algo} ({type(model).__name__}) on {env_id} after {timesteps} steps: "
        f"evaluated return {mean_return:.1f} +/- {std_return:.1f} (10 episodes)"
    )
    return float(mean_return)  # type: ignore[arg-type]


def bench(
    suite_path: str,
    results: str | None,
    jobs: int,
    shard_text: str | None,
    dry_run: bool,
    report: bool,
    checkpoint_freq: int | None = None,
    restart_lost: bool = False,
    labels: str | None = None,
) -> int:
    """Run a suite (or one shard of it); write the report once every run of the suite is finished. Exit status: 0
    every run of the shard finished, 1 some failed or lost their checkpoints (and were not ``restart_lost``),
    :data:`RESUMABLE_EXIT` interrupted (the same command resumes). ``labels``: comma-separated labels, to train
    only their runs (e.g. a screen before the runs that depend on it)."""
    from sb3_stabq.bench.runner import is_done, run_suite, train_command
    from sb3_stabq.bench.suite import (
        SuiteError,
        load_suite,
        parse_checkpoint_freq,
        parse_shard,
        shard,
        shard_from_environment,
    )
    from sb3_stabq.infra.resume import RESUMABLE_EXIT
    from sb3_stabq.zoo import register

    register()
    import rl_zoo3.utils

    suite = load_suite(suite_path, known_algos=set(rl_zoo3.utils.ALGOS))
    if checkpoint_freq is not None:
        suite = dataclasses.replace(suite, checkpoint_freq=parse_checkpoint_freq(checkpoint_freq, "--checkpoint-freq"))
    folder = results or f"results/{suite.name}"
    chosen = None
    if labels is not None:
        chosen = [label.strip() for label in labels.split(",") if label.strip()]
        unknown = sorted(set(chosen) - set(suite.labels))
        if unknown or not chosen:
            raise SuiteError(f"--labels {labels!r}: {unknown or 'no label'} not among the suite's labels {suite.labels}")
    runs = shard(suite.runs(chosen), *parse_shard(shard_text or shard_from_environment()))
    if dry_run:
        for run in runs:
            state = "done" if is_done(run, folder) else "todo"
            print(f"{state}  {run.key}: {' '.join(train_command(run, suite, folder))}")
        return 0
    try:
        counts = run_suite(suite, folder, runs, jobs, argv=sys.argv, restart_lost=restart_lost)
    except KeyboardInterrupt:
        return RESUMABLE_EXIT
    if report and all(is_done(run, folder) for run in suite.runs()):
        write_final_report(folder)
    elif report:
        print(f"report not written: runs of {suite.name} are still missing (other shards?); `sb3-stabq report {folder}` later")
    if counts.get("failed") or counts.get("lost"):
        return 1
    return RESUMABLE_EXIT if counts.get("interrupted") else 0


def write_final_report(results: str) -> None:
    """The report of a finished suite, written by the shard that finished it. A SIGTERM meanwhile (a scheduler's
    warning before a time limit) waits for it: every run is done, and a report cut short would be written by nobody
    (seen on Slurm, tests/test_slurm.py). Two shards that finish at once write it one at a time."""
    from sb3_stabq.bench.runner import claim

    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with claim(Path(results) / "report") as claimed:
            if claimed:
                write_reports(results)
            else:
                print(f"report: being written by another process into {results}")
    finally:
        signal.signal(signal.SIGTERM, previous)


def write_reports(results: str, reps: int = 2000) -> None:
    """``summary.md`` (every label's numbers and plots) and, when the suite states claims, ``claims.md`` (their
    verdicts) in the results folder."""
    from sb3_stabq.bench.aggregate import write_report
    from sb3_stabq.bench.claims import write_claims

    print(f"report: {write_report(results, reps=reps)}")
    claims = write_claims(results)
    if claims is not None:
        print(f"claims: {claims}")


def repack_checkpoints(path: str) -> int:
    """Repack every checkpoint folder (``checkpoints/`` of a run) under ``path``; the bytes saved."""
    from sb3_stabq.infra.checkpoint import CheckpointStore

    root = Path(path)
    if not root.exists():
        raise FileNotFoundError(f"{path} does not exist: name a run folder, a results folder, or a checkpoints folder")
    folders = [root] if (root / "buffer").is_dir() else sorted(p.parent for p in root.rglob("buffer") if p.is_dir())
    saved = 0
    for folder in folders:
        before = sum(f.stat().st_size for f in (folder / "buffer").iterdir())
        saved_here = CheckpointStore(folder).repack()
        print(f"{folder}: {before / 2**20:.1f} MiB of chunks, {saved_here / 2**20:.1f} MiB saved")
        saved += saved_here
    return saved


def _demo_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    demo(args.algo, args.env, args.timesteps, args.seed, args.learning_starts, args.asymmetry)


def _bench_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    from sb3_stabq.bench.suite import SuiteError

    try:
        code = bench(
            args.suite,
            args.results,
            args.jobs,
            args.shard,
            args.dry_run,
            not args.no_report,
            args.checkpoint_freq,
            args.restart_lost,
            args.labels,
        )
    except SuiteError as error:
        parser.exit(2, f"sb3-stabq bench: error: {error}\n")
    sys.exit(code)


def _report_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    from sb3_stabq.bench.suite import SuiteError

    try:
        write_reports(args.results, reps=args.reps)
    except (SuiteError, FileNotFoundError) as error:
        parser.exit(2, f"sb3-stabq report: error: {error}\n")


def _repack_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    try:
        repack_checkpoints(args.path)
    except FileNotFoundError as error:
        parser.exit(2, f"sb3-stabq repack-checkpoints: error: {error}\n")


def _tune_alpha_command(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    from sb3_stabq.bench.tune_alpha import TuneAlphaError
    from sb3_stabq.bench.tune_alpha import main as tune_alpha

    try:
        tune_alpha(args)
    except TuneAlphaError as error:
        parser.exit(2, f"sb3-stabq tune-alpha: error: {error}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``sb3-stabq`` parser; each subcommand's parser names its handler (``handler``)."""
    parser = argparse.ArgumentParser(prog="sb3-stabq", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    demo_parser = commands.add_parser("demo", help="train briefly on an embedded environment and evaluate")
    demo_parser.set_defaults(handler=_demo_command)
    demo_parser.add_argument("--algo", choices=ALGORITHMS, default="td2gn")
    demo_parser.add_argument("--env", default="Pendulum-v1", help="a Gymnasium id with a Box action space")
    demo_parser.add_argument("--timesteps", type=int, default=15_000)
    demo_parser.add_argument("--learning-starts", type=int, default=1_000)
    demo_parser.add_argument("--asymmetry", type=float, default=None, help="alpha of the critic loss (AQL default 0.6)")
    demo_parser.add_argument("--seed", type=int, default=0)
    bench_parser = commands.add_parser("bench", help="run a benchmark suite (zoo_configs/*.yml) as RL Zoo training runs")
    bench_parser.set_defaults(handler=_bench_command)
    bench_parser.add_argument("suite", help="the suite's YAML file")
    bench_parser.add_argument("--results", default=None, help="results folder (default results/SUITE_NAME), shareable")
    bench_parser.add_argument(
        "--jobs", type=int, default=1, help="runs trained at a time (each with its label's threads, 1 by default)"
    )
    bench_parser.add_argument(
        "--shard",
        default=None,
        help="i/N: run every N-th run starting at the i-th (default: the task of a Slurm job array, else 1/1)",
    )
    bench_parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=None,
        help="steps between the checkpoints a run resumes from after an interruption (default: the suite's "
        "budget.checkpoint_freq, else 50000; 0: none, an interrupted run starts again)",
    )
    bench_parser.add_argument(
        "--restart-lost",
        action="store_true",
        help="train again from step 0 the unfinished runs whose checkpoints are gone (refused otherwise)",
    )
    bench_parser.add_argument("--labels", default=None, help="A,B: train only the runs of these labels")
    bench_parser.add_argument("--dry-run", action="store_true", help="list the runs and their zoo commands")
    bench_parser.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    report_parser = commands.add_parser("report", help="(re)write summary.md, claims.md and the plots of a results folder")
    report_parser.set_defaults(handler=_report_command)
    report_parser.add_argument("results", help="a results folder written by `sb3-stabq bench`")
    report_parser.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")
    repack_parser = commands.add_parser(
        "repack-checkpoints",
        help="rewrite the checkpoints whose buffer chunks hold every next observation in the smaller encoded form",
    )
    repack_parser.set_defaults(handler=_repack_command)
    repack_parser.add_argument("path", help="a run folder, a results folder, or a checkpoints folder")
    tune_parser = commands.add_parser(
        "tune-alpha", help="an Optuna study of alpha alone (other hyperparameters from the zoo YAML), K seeds per trial"
    )
    tune_parser.set_defaults(handler=_tune_alpha_command)
    from sb3_stabq.bench.tune_alpha import add_arguments

    add_arguments(tune_parser)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.handler(args, parser)


if __name__ == "__main__":
    main()
