"""Run a suite as RL Zoo training runs: several at a time, resumable, shardable over a shared results folder.

Layout of a results folder::

    suite.yml                      the suite it holds (a different suite is refused)
    commands.txt, machine.json     every invocation (command line, host, date) and each machine (host, CPU and the
                                   CPU's kernel-selecting extensions, `cpu_flags`)
    runs/ENV/LABEL/seed_S/         the zoo's log folder: ALGO/ENV_1/evaluations.npz, monitor, config, model
      checkpoints/                 the run's checkpoints (sb3_stabq.infra.resume), deleted once it is finished;
                                   a resumed run continues in the zoo's next folder (ALGO/ENV_2, ...), which then
                                   holds the whole run (evaluations, monitor, best model, final model)
      attempts.jsonl               a line per start (`started`, host, CPU and `cpu_flags`, commit) and one per end
                                   (`ended`: the start time of the attempt it closes, wall time, exit code, peak
                                   memory); an attempt killed by SIGKILL has no end line
      attempts_lost.jsonl          the attempts of earlier starts whose progress was lost (the run started again
                                   from step 0), kept for the record of the compute they took
    runs/ENV/LABEL/seed_S/run.json written last: the run is finished (never redone)
    zoo/LABEL/ALGO/ENV_S           links to the runs in the layout of the zoo's plots:
                                   rl_zoo3 all_plots -a ALGO -e ENV -f zoo/LABEL ... -o scores.pkl
    logs/ENV__LABEL__seed_S.log    the zoo's output, every attempt appended
"""

from __future__ import annotations

import concurrent.futures
import datetime
import fcntl
import json
import os
import platform
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np
import yaml
from tqdm import tqdm

from sb3_stabq.bench.suite import Run, Suite, SuiteError, extends, parse_suite
from sb3_stabq.infra.resume import RESUMABLE_EXIT
from sb3_stabq.networks.native import cpu_flags

DONE_FILE = "run.json"
CHECKPOINTS = "checkpoints"
ATTEMPTS = "attempts.jsonl"
LOST_ATTEMPTS = "attempts_lost.jsonl"
RESTART_MARK = "restarted from step 0"  # the log line after which earlier checkpoint lines no longer count
CHECKPOINT_LINE = re.compile(r"^Checkpoint at step (\d+) written", re.MULTILINE)  # ResumableTraining's (verbose=1)
STOP_GRACE_S = 100.0  # for a zoo run to write its checkpoint after SIGTERM (Slurm's --signal=B:TERM@120 leaves 120 s)


def _die_with_parent() -> None:
    """In a zoo child (Linux): receive SIGTERM when the runner dies, even by SIGKILL, instead of training on as an
    orphan into a run folder that the next runner starts afresh."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class _ZooProcesses:
    """The zoo processes this runner started, so that an interrupted runner stops them instead of leaving them
    training (a Ctrl-C reaches them too, but a signal sent to the runner alone does not)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._reaped = threading.Condition(self._lock)
        self._running: set[subprocess.Popen] = set()
        self._stopping = False

    @property
    def stopping(self) -> bool:
        return self._stopping

    def run(self, command: list[str], log: IO[str]) -> tuple[int, int] | None:
        """Run ``command`` to its end (also when stopped): its exit status and peak memory (RSS, KiB); ``None`` if it
        was not started because the runner is stopping."""
        # PYTHONSAFEPATH: `python -m` would put the working directory before PYTHONPATH, so a checkout's sb3_stabq/
        # would shadow the package of CODE= (queue.sh) that the runner itself imports and records
        environment = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONSAFEPATH": "1"}
        with self._lock:
            if self._stopping:
                return None
            process = subprocess.Popen(
                command, stdout=log, stderr=subprocess.STDOUT, env=environment, preexec_fn=_die_with_parent
            )
            self._running.add(process)
        try:
            _, status, usage = os.wait4(process.pid, 0)  # only this thread reaps it: stop() waits for this
            process.returncode = os.waitstatus_to_exitcode(status)
        finally:
            with self._lock:
                self._running.discard(process)
                self._reaped.notify_all()
        return process.returncode, usage.ru_maxrss

    def stop(self, grace_s: float = STOP_GRACE_S) -> None:
        """SIGTERM every zoo run (each writes a checkpoint and exits); SIGKILL those still running after ``grace_s``.
        Returns once every one has been reaped by its :meth:`run`, which records its exit status and memory."""
        with self._lock:
            self._stopping = True
            running = list(self._running)
        for process in running:
            process.terminate()
        deadline = time.monotonic() + grace_s
        with self._lock:
            while self._running and self._reaped.wait(max(deadline - time.monotonic(), 0)):
                pass
            late = list(self._running)
        for process in late:
            process.kill()
        with self._lock:
            self._reaped.wait_for(lambda: not self._running, timeout=10)


def zoo_hyperparams_entry(algo: str, env: str) -> dict[str, Any] | None:
    """The zoo YAML entry ``rl_zoo3 train --algo ALGO --env ENV`` reads (ours for our algorithms; the file's
    ``default`` entry for an environment without one), or ``None``."""
    import rl_zoo3

    from sb3_stabq.zoo import ZOO_ALGOS, zoo_entries

    if algo in ZOO_ALGOS:
        entries = zoo_entries(algo)
    else:
        path = Path(rl_zoo3.__file__).parent / "hyperparams" / f"{algo}.yml"
        if not path.exists():
            return None
        entries = yaml.load(path.read_text(), Loader=yaml.UnsafeLoader) or {}
    return entries.get(env, entries.get("default"))  # the zoo falls back to a `default` entry too


def check_runnable(suite: Suite) -> None:
    """Every environment is registered and every (algorithm, environment) has a zoo YAML entry."""
    import gymnasium as gym

    from sb3_stabq.zoo import register

    register()
    for env in suite.envs:
        if env not in gym.registry:
            raise SuiteError(f"{suite.name}: environment {env!r} is not registered; install its extra or fix the id")
    for label, (algo, _) in suite.algorithms.items():
        for env in suite.envs_of(label):
            if zoo_hyperparams_entry(algo, env) is None:
                raise SuiteError(
                    f"{suite.name}: no RL Zoo hyperparameters for {algo} on {env} (algorithm {label}); "
                    f"add an entry to {algo}.yml, or leave {env} out of the label's `envs`"
                )


def train_command(run: Run, suite: Suite, results: str | os.PathLike) -> list[str]:
    """``python -m sb3_stabq.zoo train ...`` for one run (the zoo's CLI with our algorithms registered), with the
    suite's callbacks as zoo ``callback`` entries: the Q diagnostic, and the checkpoints of a resumable run."""
    hyperparams = dict(run.hyperparams)
    run_dir = run.directory(results)
    callbacks: list[dict[str, Any]] = []
    if suite.q_overestimation is not None:
        wrapper = hyperparams.get("env_wrapper", (zoo_hyperparams_entry(run.algo, run.env) or {}).get("env_wrapper"))
        kwargs = {**suite.q_overestimation, "log_path": str(run_dir), "env_wrapper": wrapper}
        callbacks.append({"sb3_stabq.infra.callbacks.QOverestimationCallback": kwargs})
    if suite.checkpoint_freq:
        kwargs = {"save_path": str(run_dir / CHECKPOINTS), "checkpoint_freq": suite.checkpoint_freq}
        callbacks.append({"sb3_stabq.infra.resume.ResumableTraining": kwargs})
    if callbacks:
        hyperparams["callback"] = callbacks
    command = [
        sys.executable, "-m", "sb3_stabq.zoo", "train",
        "--algo", run.algo, "--env", run.env, "--seed", str(run.seed),
        "-n", str(suite.n_timesteps), "--eval-freq", str(suite.eval_freq), "--eval-episodes", str(suite.eval_episodes),
        "-f", str(run.directory(results)), "--num-threads", str(run.threads),
    ]  # fmt: skip
    if hyperparams:
        command += ["-params", *(f"{key}:{value!r}" for key, value in hyperparams.items())]
    return command


def _attempt_number(zoo_run: Path) -> int:
    suffix = zoo_run.name.rsplit("_", 1)[-1]
    return int(suffix) if suffix.isdigit() else 0


def evaluations_file(run_dir: Path) -> Path | None:
    """The ``evaluations.npz`` of the run's newest zoo folder (``ALGO/ENV_<n>``, highest ``n``) that has one: after a
    resumption, the folder that holds every evaluation."""
    found = sorted(run_dir.glob("*/*/evaluations.npz"), key=lambda path: _attempt_number(path.parent))
    return found[-1] if found else None


def _record_attempt(run_dir: Path, entry: dict[str, Any]) -> None:
    with open(run_dir / ATTEMPTS, "a") as attempts:
        attempts.write(json.dumps(entry) + "\n")


def has_checkpoint(run_dir: Path) -> bool:
    return any((run_dir / CHECKPOINTS).glob("step_*/MANIFEST.json"))


def _read_attempts(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def lost_checkpoint_step(log_path: Path) -> int | None:
    """The step of the newest checkpoint that the run's log says was written since its last start from step 0, or
    ``None``: where the run folder then holds no checkpoint, that progress was lost (a new checkout or another machine
    without the gitignored checkpoints), and starting again from 0 must be asked for."""
    if not log_path.exists():
        return None
    since_restart = log_path.read_text(errors="replace").rsplit(RESTART_MARK, 1)[-1]
    steps = [int(step) for step in CHECKPOINT_LINE.findall(since_restart)]
    return max(steps) if steps else None


def _log_path(run: Run, results: str | os.PathLike) -> Path:
    return Path(results) / "logs" / f"{run.env.replace('/', '_')}__{run.label}__seed_{run.seed}.log"


def is_done(run: Run, results: str | os.PathLike) -> bool:
    return (run.directory(results) / DONE_FILE).exists()


@contextmanager
def claim(run_dir: Path) -> Iterator[bool]:
    """An exclusive lock on ``run_dir.lock`` (released when the process dies, so a crash never blocks a rerun)."""
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    with open(run_dir.with_name(run_dir.name + ".lock"), "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def execute(
    run: Run, suite: Suite, results: str | os.PathLike, zoo_processes: _ZooProcesses, restart_lost: bool = False
) -> dict[str, Any]:
    """Train one run unless it is finished or being trained elsewhere. An unfinished run resumes from its newest
    checkpoint; one without a checkpoint is started afresh, unless its log says that it had written one (the
    checkpoints were lost): that run is refused (status ``lost``) unless ``restart_lost``. A restarted run keeps the
    record of its earlier attempts in ``attempts_lost.jsonl``."""
    run_dir = run.directory(results)
    log_path = _log_path(run, results)
    with claim(run_dir) as claimed:
        if not claimed:
            return {"status": "busy"}
        if is_done(run, results):
            return {"status": "skipped"}
        resumed = suite.checkpoint_freq > 0 and has_checkpoint(run_dir)
        restarted = run_dir.exists() and not resumed
        lost_step = lost_checkpoint_step(log_path) if restarted else None
        if lost_step is not None and not restart_lost:
            return {"status": "lost", "step": lost_step, "log": str(log_path), "checkpoints": str(run_dir / CHECKPOINTS)}
        if restarted:
            earlier = _read_attempts(run_dir / LOST_ATTEMPTS) + _read_attempts(run_dir / ATTEMPTS)
            shutil.rmtree(run_dir)
            run_dir.mkdir(parents=True)
            if earlier:
                (run_dir / LOST_ATTEMPTS).write_text("".join(json.dumps(attempt) + "\n" for attempt in earlier))
        command = train_command(run, suite, results)
        log_path.parent.mkdir(parents=True, exist_ok=True)
        run_dir.mkdir(parents=True, exist_ok=True)
        if zoo_processes.stopping:
            return {"status": "stopped"}
        start, started = time.time(), datetime.datetime.now().isoformat(timespec="seconds")
        started_on = {"host": socket.gethostname(), "cpu": _cpu_name(), "cpu_flags": kernel_cpu_flags()}
        _record_attempt(run_dir, {"started": started, **started_on, **code_version()})
        with open(log_path, "a") as log:
            if restarted:
                lost = f"; the progress to the checkpoint of step {lost_step} was lost" if lost_step is not None else ""
                log.write(f"\n=== {started}: {RESTART_MARK}{lost}\n")
            log.write(f"\n=== {started} {socket.gethostname()}: {command}\n")
            log.flush()
            finished = zoo_processes.run(command, log)
        if finished is None:  # the runner began stopping in between: nothing ran
            _record_attempt(run_dir, {"ended": started, "wall_s": 0.0, "returncode": None, "max_rss_mib": 0})
            return {"status": "stopped"}
        returncode, max_rss_kib = finished
        ended = {"wall_s": round(time.time() - start, 1), "returncode": returncode, "max_rss_mib": round(max_rss_kib / 1024)}
        _record_attempt(run_dir, {"ended": started, **ended})
        if returncode == RESUMABLE_EXIT:
            return {"status": "interrupted", "log": str(log_path)}
        evaluations = evaluations_file(run_dir)
        if returncode != 0 or evaluations is None:
            return {"status": "failed", "returncode": returncode, "log": str(log_path), "restarted": restarted}
        with np.load(evaluations) as data:
            n_evaluations, final = len(data["timesteps"]), float(np.mean(data["results"][-1]))
        if n_evaluations < suite.n_timesteps // suite.eval_freq:
            # The zoo saves and exits 0 when its training is interrupted (Ctrl-C): that run is not finished.
            return {
                "status": "failed",
                "returncode": "0 before the last evaluation",
                "log": str(log_path),
                "restarted": restarted,
            }
        lines, lost_lines = _read_attempts(run_dir / ATTEMPTS), _read_attempts(run_dir / LOST_ATTEMPTS)
        starts, ends = [a for a in lines if "started" in a], [a for a in lines if "ended" in a]
        record = {
            "label": run.label, "algo": run.algo, "env": run.env, "seed": run.seed, "command": command,
            "wall_s": round(sum(a["wall_s"] for a in ends), 1), "attempts": len(starts),
            # an attempt whose runner was killed by SIGKILL records no end, and its time is not in wall_s
            "attempts_without_end": len(starts) - len(ends),
            "max_rss_mib": max(a["max_rss_mib"] for a in ends), "final_score": final,
            # earlier starts whose progress was lost (the run started again from 0): compute spent, not in wall_s
            "lost_attempts": sum("started" in a for a in lost_lines),
            "lost_wall_s": round(sum(a.get("wall_s", 0.0) for a in lost_lines), 1),
            "evaluations": str(evaluations.relative_to(run_dir)),
            # the package's commit of every attempt (one run can span commits only by resuming across them)
            "commits": sorted({a["commit"] for a in starts if a.get("commit")}),
            "dirty": any(a.get("dirty", False) for a in starts),
            "host": socket.gethostname(), "finished": datetime.datetime.now().isoformat(timespec="seconds"),
        }  # fmt: skip
        (run_dir / DONE_FILE).write_text(json.dumps(record, indent=1))
        shutil.rmtree(run_dir / CHECKPOINTS, ignore_errors=True)  # the replay buffer: gigabytes, of no use any more
        _link_for_zoo_plots(run, results, evaluations.parent)
        return {"status": "done", "restarted": restarted, "resumed": resumed, **record}


def _link_for_zoo_plots(run: Run, results: str | os.PathLike, zoo_run: Path) -> None:
    """``zoo/LABEL/ALGO/ENV_SEED`` -> the run's zoo folder: one folder per label with every seed inside, as
    ``rl_zoo3 all_plots -f`` expects (the zoo itself numbers runs in start order, which cannot name a seed)."""
    env_name = zoo_run.name.rsplit("_", 1)[0]
    link = Path(results) / "zoo" / run.label / run.algo / f"{env_name}_{run.seed}"
    link.parent.mkdir(parents=True, exist_ok=True)
    if link.is_symlink():
        link.unlink()
    link.symlink_to(os.path.relpath(zoo_run, link.parent))


def code_version() -> dict[str, Any]:
    """The git commit of the package that trains (``commit``; ``None`` outside a git checkout) and whether its
    files differ from that commit (``dirty``: uncommitted changes under ``sb3_stabq/``, the algorithms and their zoo
    hyperparameters), so that a run records the code that computed it."""
    import sb3_stabq

    package = Path(sb3_stabq.__file__).resolve().parent

    def git(*arguments: str) -> str | None:
        try:
            done = subprocess.run(["git", *arguments], cwd=package, capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no", "--", ".") if commit else None
    return {"commit": commit, "dirty": bool(status)}


def _cpu_name() -> str:
    if Path("/proc/cpuinfo").exists():
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


# The CPU extensions that decide which kernels a run computes with, not only how fast: AVX2 / AVX-512 (Inductor's
# vector code, the native GroupNorm kernel of sb3_stabq.networks.native) and native bfloat16 (precision="bf16").
# Two machines of one CPU name can differ in them (a cloud VM's model name hides the generation).
KERNEL_CPU_FLAGS = ("avx2", "avx512f", "avx512_bf16", "amx_bf16")


def kernel_cpu_flags() -> str:
    """The flags of ``KERNEL_CPU_FLAGS`` this CPU has, space-separated (empty where ``/proc/cpuinfo`` is absent)."""
    return " ".join(flag for flag in KERNEL_CPU_FLAGS if flag in cpu_flags())


def machine_description() -> dict[str, Any]:
    import stable_baselines3
    import torch

    return {
        "cpu": _cpu_name(), "cpu_flags": kernel_cpu_flags(), "cores": os.cpu_count(), "platform": platform.platform(),
        "python": platform.python_version(), "torch": torch.__version__, "stable_baselines3": stable_baselines3.__version__,
    }  # fmt: skip


def machine_key(description: dict[str, Any]) -> str:
    """``machine.json``'s key for this host: its name, CPU and CPU flags (one recycled VM name may be several machines)."""
    return f"{socket.gethostname()}, {description['cpu']}, {description['cpu_flags'] or 'no listed cpu flags'}"


def prepare_results(suite: Suite, results: str | os.PathLike, argv: list[str]) -> None:
    """Create or reopen the results folder; refuse one that holds another suite (its runs would be mixed up)."""
    folder = Path(results)
    folder.mkdir(parents=True, exist_ok=True)
    stored = folder / "suite.yml"
    extended = False
    if stored.exists() and stored.read_text() != suite.source:
        if not extends(suite, parse_suite(stored.read_text(), str(stored))):
            raise SuiteError(
                f"{folder} holds the results of a different suite (see {stored}): this one changes the command of some "
                "of its runs or their budget. Pass another --results folder, or move that one away to start over "
                "(a suite may only add labels, environments or seeds to the runs of the folder's)"
            )
        extended = True
    stored.write_text(suite.source)
    machines_file = folder / "machine.json"  # one entry per host: shards may run on several machines
    machines = json.loads(machines_file.read_text()) if machines_file.exists() else {}
    description = machine_description()
    machines[machine_key(description)] = description  # entries of earlier files (keyed without flags) stay
    machines_file.write_text(json.dumps(machines, indent=1))
    with open(folder / "commands.txt", "a") as commands:
        stamp = datetime.datetime.now().isoformat(timespec="seconds")
        if extended:
            commands.write(f"{stamp} {socket.gethostname()}: suite.yml replaced by an extension of it (runs added)\n")
        commands.write(f"{stamp} {socket.gethostname()}: {' '.join([Path(argv[0]).name, *argv[1:]])}\n")


def _raise_keyboard_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _outcome_line(run: Run, outcome: dict[str, Any]) -> str:
    status = outcome["status"]
    if status == "done":
        again = " (restarted an interrupted run)" if outcome["restarted"] else ""
        again += " (resumed from its checkpoint)" if outcome["resumed"] else ""
        return f"done    {run.key}: final score {outcome['final_score']:.2f} in {outcome['wall_s']:.0f} s{again}"
    if status == "interrupted":
        return f"interrupted {run.key}: stopped by a signal after writing a checkpoint; the same command resumes it"
    if status == "failed":
        return f"FAILED  {run.key}: exit code {outcome['returncode']}, see {outcome['log']}"
    if status == "lost":
        return (
            f"LOST    {run.key}: its log ({outcome['log']}) says a checkpoint was written at step {outcome['step']}, "
            f"but {outcome['checkpoints']} holds none (checkpoints are gitignored: a new checkout or another machine "
            "lacks them). Copy that folder back to resume the run, or pass --restart-lost to train it again from "
            "step 0 (its earlier attempts are kept in attempts_lost.jsonl)"
        )
    if status == "busy":
        return f"busy    {run.key}: another process is training it; left to that process"
    if status == "skipped":
        return f"skipped {run.key}: finished by another process"
    return f"stopped {run.key}: the runner is stopping"


def run_suite(
    suite: Suite,
    results: str | os.PathLike,
    runs: list[Run],
    jobs: int = 1,
    argv: list[str] | None = None,
    restart_lost: bool = False,
) -> dict[str, int]:
    """Train ``runs`` (a shard of the suite) ``jobs`` at a time with a progress bar; return how many ended in each
    status (``done``, ``failed``, ``interrupted``, ``lost``, ...); ``restart_lost``: see :func:`execute`."""
    if jobs < 1:
        raise SuiteError(f"--jobs must be >= 1, got {jobs}")
    check_runnable(suite)
    prepare_results(suite, results, argv or sys.argv)
    pending = []
    for run in runs:
        zoo_run = evaluations_file(run.directory(results)) if is_done(run, results) else None
        if zoo_run is None:
            pending.append(run)
        else:
            _link_for_zoo_plots(run, results, zoo_run.parent)
    counts: dict[str, int] = {}
    zoo_processes = _ZooProcesses()
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=jobs)
    previous_sigterm = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    previous_sigint = signal.getsignal(signal.SIGINT)
    try:
        with tqdm(total=len(runs), initial=len(runs) - len(pending), desc=suite.name, unit="run") as progress:
            futures = {pool.submit(execute, run, suite, results, zoo_processes, restart_lost): run for run in pending}
            for future in concurrent.futures.as_completed(futures):
                run, outcome = futures[future], future.result()
                counts[outcome["status"]] = counts.get(outcome["status"], 0) + 1
                progress.write(_outcome_line(run, outcome))
                progress.update()
    except KeyboardInterrupt:
        # Start no more runs and stop the running ones: each writes a checkpoint (or, without checkpoints, its
        # unfinished folder restarts on the next call). A second signal (a Ctrl-C pressed twice, a scheduler that
        # signals the job's group and its script too) must not cut that short: the runs would die mid-checkpoint.
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print(f"stopping: waiting up to {STOP_GRACE_S:.0f} s for the running runs' checkpoints", flush=True)
        pool.shutdown(wait=False, cancel_futures=True)
        zoo_processes.stop()
        print(f"interrupted: finished runs are kept in {results}; the same command resumes the suite", flush=True)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous_sigterm)
        signal.signal(signal.SIGINT, previous_sigint)
    pool.shutdown()
    return counts
