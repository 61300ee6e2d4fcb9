"""``benchmarks/tools/slurm/bench_array.sbatch`` on a real Slurm (a single-node cluster started by the test, as the
PostgreSQL test starts its server): a 2-task array shards a suite, its time limit's SIGTERM (``--signal=B:TERM@120``)
reaches the runner, the task requeues itself and resumes its runs from their checkpoints, every run is trained
exactly once, and the last task writes the report."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from slurm import missing_binaries, slurm_cluster

from sb3_stabq.bench.runner import ATTEMPTS, LOST_ATTEMPTS, RESTART_MARK
from sb3_stabq.bench.suite import load_suite
from sb3_stabq.infra.resume import RESUMABLE_EXIT

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "tools" / "slurm" / "bench_array.sbatch"
# 4 runs of 2 x 4000 steps per task: a task outlasts the first minute, when its time limit's signal comes
SUITE = {
    "name": "slurm_array",
    "envs": ["Pendulum-v1"],
    "seeds": [0, 1],
    "budget": {"n_timesteps": 4000, "eval_freq": 500, "eval_episodes": 2, "checkpoint_freq": 500},
    "hyperparams": {"learning_starts": 100, "policy_kwargs": "dict(net_arch=[32, 32])"},
    "algorithms": {"A": {"algo": "td2gn"}, "B": {"algo": "td2gn", "hyperparams": {"tau": 0.05}}},
}
# The script's own resources are a real node's (2 CPUs and 16 GB per task); this node has 2 CPUs for both tasks.
# --time=3: Slurm signals the batch script 120 s before the limit, one minute into each start of a task.
SBATCH = ["sbatch", "--parsable", "--array=1-2", "--cpus-per-task=1", "--mem=512M", "--time=3"]


def _attempts(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def _job_states(job: str, environment: dict[str, str]) -> list[str]:
    shown = subprocess.run(
        ["squeue", "-h", "-j", job, "-o", "%i %T"], env=environment, capture_output=True, text=True, timeout=30
    )
    return shown.stdout.split("\n") if shown.stdout.strip() else []


def _resumptions(run_dir: Path, log: str) -> int:
    """Check a finished run's attempts against its log; the number of attempts that resumed from a checkpoint."""
    # each attempt (its log section, its exit status in order: those of attempts restarted from 0 first) ended by
    # the signal: after a checkpoint (75), or killed before its training began (-15; None: the runner was already
    # stopping), with no step taken; the attempt after one that wrote a checkpoint resumed from it
    sections = re.split(r"^=== \S+ \S+: \[", log, flags=re.MULTILINE)[1:]
    attempts = [*_attempts(run_dir / LOST_ATTEMPTS), *_attempts(run_dir / ATTEMPTS)]
    ends = [attempt["returncode"] for attempt in attempts if "ended" in attempt]
    assert len(ends) == len(sections) == sum("started" in a for a in attempts) and ends[-1] == 0, (ends, log[-3000:])
    resumed, checkpoint = 0, None  # the newest checkpoint so far
    for section, returncode in zip(sections, ends, strict=True):
        assert returncode in (0, RESUMABLE_EXIT, -signal.SIGTERM, None), (returncode, section[-3000:])
        assert ("Stopped by signal 15" in section) == (returncode == RESUMABLE_EXIT), section[-3000:]
        written = re.findall(r"^Checkpoint at step (\d+) written", section, re.MULTILINE)
        if returncode in (-signal.SIGTERM, None):
            assert not written, section[-3000:]
        else:
            if checkpoint is not None:
                assert f"Resumed from step {checkpoint} " in section, (checkpoint, section[-3000:])
                resumed += 1
            checkpoint = written[-1] if written else checkpoint
        if RESTART_MARK in section:  # the runner found no checkpoint: the next attempt starts from step 0
            checkpoint = None
    return resumed


@pytest.mark.integration
def test_a_slurm_array_is_sharded_signalled_requeued_and_trains_every_run_once(tmp_path):
    missing = missing_binaries()
    if missing:
        pytest.skip(f"no Slurm here ({', '.join(missing)} not found): apt-get install slurm-wlm munge (.ci/run does)")
    suite_file, results = tmp_path / "slurm_array.yml", tmp_path / "results"
    suite_file.write_text(yaml.safe_dump(SUITE))
    runs = load_suite(suite_file).runs()
    started = time.time()
    with slurm_cluster(tmp_path / "cluster") as environment:
        environment["PATH"] = f"{Path(sys.executable).parent}:{environment['PATH']}"  # sb3-stabq for the batch script
        submitted = subprocess.run(
            [*SBATCH, str(SCRIPT), str(suite_file), str(results)],
            cwd=tmp_path, env=environment, capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        assert submitted.returncode == 0, submitted.stderr
        job = submitted.stdout.strip().split(";")[0]
        deadline = time.time() + 600
        while _job_states(job, environment) and time.time() < deadline:
            time.sleep(2)
        assert not _job_states(job, environment), f"the array did not finish in 600 s: {_job_states(job, environment)}"
    outputs = {task: (tmp_path / f"slurm-{job}_{task}.out").read_text() for task in (1, 2)}
    # sharding: each task trained its own half of the suite (every 2nd run), and together all of it
    trained = {task: set(re.findall(r"^done    (\S+/\S+/seed \d+)", text, re.MULTILINE)) for task, text in outputs.items()}
    assert trained[1] == {runs[0].key, runs[2].key} and trained[2] == {runs[1].key, runs[3].key}, outputs
    # the time limit's SIGTERM reached the runner of every task, which checkpointed and requeued that task alone: each
    # requeue the controller logged is one the task's script asked for (a requeue of the array's id would take its
    # running and finished siblings along)
    controller_log = (tmp_path / "cluster" / "slurmctld.log").read_text()
    for task, text in outputs.items():
        asked = text.count(f"interrupted: requeueing job {job}_{task},")
        done = len(re.findall(rf"Requeuing JobId={job}_{task}\(", controller_log))
        assert asked >= 1 and asked == done, (task, asked, done, text[-3000:])
    resumed_logs = 0
    for run in runs:
        run_dir = run.directory(results)
        record = json.loads((run_dir / "run.json").read_text())
        with np.load(run_dir / record["evaluations"]) as evaluations:  # every evaluation once, in order
            assert evaluations["timesteps"].tolist() == list(range(500, 4001, 500)), run.key
        log = (results / "logs" / f"Pendulum-v1__{run.label}__seed_{run.seed}.log").read_text()
        resumed_logs += _resumptions(run_dir, log)
        assert record["attempts"] == sum("started" in a for a in _attempts(run_dir / ATTEMPTS))
        assert not (run_dir / "checkpoints").exists()
    assert resumed_logs >= 2, "fewer than 2 attempts resumed a run from its checkpoint"
    assert (results / "summary.md").exists(), "the last task did not write the report"
    print(f"the Slurm array test took {time.time() - started:.0f} s")
