"""Copy finished runs of one suite into another suite's results folder, where both suites run the same command.

    python benchmarks/tools/reuse_runs.py SOURCE_SUITE.yml SOURCE_RESULTS SOURCE_LABEL TARGET_SUITE.yml TARGET_RESULTS \
        TARGET_LABEL --env ENV [--seeds 0 1]

Each seed's run folder and log are copied; its ``run.json`` keeps the original record and adds ``reused_from``
(the source folder and label; for a run trained before runs recorded their commit, ``committed_in``: the commit that
added its record). The two runs must be the same training: the same zoo algorithm, hyperparameter
overrides, budget and evaluation, which is checked. The target runner then links the copies for the zoo's plots
and skips them as finished. ``--seeds`` copies only those seeds (the rest may still be training in the source).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

from sb3_stabq.bench.runner import DONE_FILE, prepare_results
from sb3_stabq.bench.suite import Run, Suite, load_suite


def _same_training(source: Suite, target: Suite, source_label: str, target_label: str, env: str) -> None:
    differences = [
        name
        for name, a, b in [
            ("algorithm", source.algorithms[source_label][0], target.algorithms[target_label][0]),
            ("hyperparameters", source.hyperparams_of(source_label, env), target.hyperparams_of(target_label, env)),
            ("environment", env in source.envs_of(source_label), env in target.envs_of(target_label)),
            ("n_timesteps", source.n_timesteps, target.n_timesteps),
            ("eval_freq", source.eval_freq, target.eval_freq),
            ("eval_episodes", source.eval_episodes, target.eval_episodes),
            ("q_overestimation", source.q_overestimation, target.q_overestimation),
        ]
        if a != b
    ]
    if differences:
        raise SystemExit(
            f"{source_label} of {source.name} and {target_label} of {target.name} differ on {env} in {differences}"
        )


def _commit_that_added(path: Path) -> str | None:
    done = subprocess.run(
        ["git", "log", "--diff-filter=A", "--format=%H", "--", path.name], cwd=path.parent, capture_output=True, text=True
    )
    commits = done.stdout.split()
    return commits[-1] if done.returncode == 0 and commits else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name in ("source_suite", "source_results", "source_label", "target_suite", "target_results", "target_label"):
        parser.add_argument(name)
    parser.add_argument("--env", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="only these seeds (default: all)")
    args = parser.parse_args()
    source, target = load_suite(args.source_suite), load_suite(args.target_suite)
    _same_training(source, target, args.source_label, args.target_label, args.env)
    algo, hyperparams = source.algorithms[args.source_label][0], source.hyperparams_of(args.source_label, args.env)
    pairs = [
        (
            seed,
            Run(args.source_label, algo, args.env, seed, hyperparams).directory(args.source_results),
            Run(args.target_label, algo, args.env, seed, hyperparams).directory(args.target_results),
        )
        for seed in sorted(set(source.seeds) & set(target.seeds) & set(args.seeds or source.seeds))
    ]
    unfinished = [str(old) for _, old, _ in pairs if not (old / DONE_FILE).exists()]
    if unfinished:  # before the target folder records the command
        raise SystemExit(f"not finished runs, nothing copied: {', '.join(unfinished)}")
    prepare_results(target, args.target_results, ["benchmarks/tools/reuse_runs.py", *sys.argv[1:]])
    for seed, old, new in pairs:
        if (new / DONE_FILE).exists():
            print(f"kept    {new}: already finished")
            continue
        shutil.rmtree(new, ignore_errors=True)
        shutil.copytree(old, new, symlinks=True)
        record = json.loads((old / DONE_FILE).read_text())
        reused_from = {"results": args.source_results, "label": args.source_label}
        if "commits" not in record:  # trained before runs recorded their commit: the commit that added its record
            reused_from["committed_in"] = _commit_that_added(old / DONE_FILE)
        if "reused_from" in record:  # itself a copy: keep where that came from
            reused_from["earlier"] = record["reused_from"]
        record.update(label=args.target_label, reused_from=reused_from)
        (new / DONE_FILE).write_text(json.dumps(record, indent=1))
        log_name = f"{args.env.replace('/', '_')}__{{}}__seed_{seed}.log"
        old_log = Path(args.source_results) / "logs" / log_name.format(args.source_label)
        if old_log.exists():
            (Path(args.target_results) / "logs").mkdir(parents=True, exist_ok=True)
            shutil.copy2(old_log, Path(args.target_results) / "logs" / log_name.format(args.target_label))
        print(f"copied  {old} -> {new}")


if __name__ == "__main__":
    main()
