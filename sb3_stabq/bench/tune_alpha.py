"""``sb3-stabq tune-alpha``: an Optuna study of the asymmetry alpha alone, several seeds per trial.

Every other hyperparameter comes from the environment's entry in our zoo YAML (``hyperparams/{algo}.yml``), so
the answer is "the best alpha for the thesis' configuration" and is not confounded with a learning rate or a
width, as in the joint ``rl_zoo3 train -optimize`` search. Each trial trains ``--seeds`` RL Zoo runs (the
benchmark runner's ``execute``: one process per seed, resumable, locked against a second trainer) and reports
the **IQM of the seeds' final evaluations** (a seed's final evaluation: its mean return over the last
evaluation's episodes). The IQM is the mean of the middle half, so one seed that failed or got lucky moves it
less than the mean; with fewer than 4 seeds nothing is trimmed and it is the mean. Every seed's score is stored
on the trial (``seed_<s>`` user attributes).

- ``--sampler grid`` enqueues each alpha of the grid (default: thesis table 3.1's) once, when the study is
  created; workers pop them atomically from the storage, so several workers on several machines share one grid
  and no alpha is trained twice. ``--sampler tpe`` lets Optuna's TPE choose alpha in [0.001, 0.999].
- Storages: ``sqlite:///x.db``, ``postgresql://...`` (heartbeats: a killed worker's trial is failed after the
  grace period and retried with the same alpha, up to 3 times) or a journal file ``x.log`` (no heartbeats: an
  interrupted worker fails its trial on its way out, which is retried; a SIGKILLed one leaves it RUNNING).
- Training runs live in ``--results`` (default ``results/tune-alpha/STUDY``) under ``runs/ENV/ALGO_alpha_A/seed_S``:
  a finished run is never trained again, whichever trial asks for it (a retried trial reuses its seeds), and an
  interrupted one resumes from its newest checkpoint (every ``--checkpoint-freq`` steps, default 50k).
- ``--pruner median`` stops a trial whose IQM at an evaluation step is below the median of earlier trials at that
  step (Optuna's ``MedianPruner``): cheaper, but a late-blooming alpha can be cut off, and a pruned trial has no
  final score in the report.

``sb3-stabq tune-alpha --report`` writes the table of alpha against IQM with 95% bootstrap intervals over the
seeds (a row of thesis table 3.1), a plot of return against alpha, Optuna's slice and history plots, and the
YAML entry for ``hyperparams/{algo}.yml`` with a comment that records where its alpha comes from.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import json
import math
import signal
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_stabq.bench.runner import (
    DONE_FILE,
    _raise_keyboard_interrupt,
    _ZooProcesses,
    evaluations_file,
    execute,
    zoo_hyperparams_entry,
)
from sb3_stabq.bench.suite import DEFAULT_CHECKPOINT_FREQ, Run, Suite
from sb3_stabq.zoo import THESIS_OF
from sb3_stabq.zoo.study import zoo_storage

TABLE_3_1_GRID = (0.1, 0.2, 0.4, 0.5, 0.6, 0.7, 0.9, 0.99)
ALPHA_LOW, ALPHA_HIGH = 0.001, 0.999  # the search space of alpha; the grid must lie in it
TUNED_ALGOS = ("aql", "td2gn", *THESIS_OF)
HEARTBEAT_INTERVAL_S, MAX_RETRY, SQLITE_LOCK_TIMEOUT_S = 30, 3, 60.0
POLL_S = 2.0
# what Optuna says when a trial of this worker was failed by another one (as stale) while it trained
TAKEN_OVER = ("has already finished and can not be updated", "Cannot tell a FAIL trial")


class TuneAlphaError(ValueError):
    """Input that ``tune-alpha`` cannot run with; the message says what to change."""


def parse_alphas(text: str) -> list[float]:
    """``"0.1,0.2,0.4"`` -> [0.1, 0.2, 0.4]; every alpha in (0, 1), no duplicates."""
    try:
        alphas = [float(part) for part in text.split(",") if part.strip()]
    except ValueError as error:
        raise TuneAlphaError(f"--alphas {text!r}: give comma-separated numbers, e.g. 0.1,0.2,0.4,0.5 ({error})") from None
    bad = [a for a in alphas if not ALPHA_LOW <= a <= ALPHA_HIGH]
    if not alphas or bad:
        raise TuneAlphaError(
            f"--alphas {text!r}: every alpha must lie in (0, 1) (here in [{ALPHA_LOW}, {ALPHA_HIGH}]); "
            f"out of range: {bad}. 0.5 is the symmetric loss; table 3.1's grid is {','.join(map(str, TABLE_3_1_GRID))}."
        )
    if len(set(alphas)) != len(alphas):
        raise TuneAlphaError(f"--alphas {text!r} repeats a value: list each alpha once.")
    return alphas


def _retry_class() -> Any:
    """Optuna's callback that enqueues a failed trial again with the same parameters."""
    import optuna

    return getattr(optuna.storages, "RetryHeartbeatStaleTrialCallback", None) or optuna.storages.RetryFailedTrialCallback


def heartbeat_storage(url: str, heartbeat_s: int = HEARTBEAT_INTERVAL_S) -> Any:
    """
    An Optuna storage: a journal file for ``*.log``, else a database URL with heartbeats every ``heartbeat_s``
    seconds; a trial without one for 4 heartbeats is failed and retried (Optuna's retry callback). Workers that
    open a fresh database together may race to create its tables: the one that loses retries.
    """
    import optuna
    from optuna.storages import RetryFailedTrialCallback

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)  # heartbeats are "experimental"

    if url.endswith(".log"):
        Path(url).parent.mkdir(parents=True, exist_ok=True)
        return zoo_storage(url)  # the zoo's convention: a journal file
    # Optuna >= 4.9: RetryHeartbeatStaleTrialCallback / heartbeat_stale_trial_callback; before: RetryFailed...
    name = "heartbeat_stale_trial_callback" if _retry_class() is not RetryFailedTrialCallback else "failed_trial_callback"
    callbacks: dict[str, Any] = {name: _retry_class()(max_retry=MAX_RETRY)}
    # SQLite: wait for another worker's write this long before "database is locked" (pysqlite's default is 5 s)
    engine_kwargs = {"connect_args": {"timeout": SQLITE_LOCK_TIMEOUT_S}} if url.startswith("sqlite") else {}
    attempt = 0
    while True:
        try:
            return _storage_class()(
                url, engine_kwargs, heartbeat_interval=heartbeat_s, grace_period=4 * heartbeat_s, **callbacks
            )
        except Exception as error:  # sqlalchemy's errors for a bad URL, a missing driver, a server that is not there
            # Workers starting together on a fresh database race to create Optuna's tables: the loser finds them made.
            # (PostgreSQL says UniqueViolation; SQLite "UNIQUE constraint failed", e.g. on alembic_version)
            racing = any(sign in str(error) for sign in ("already exists", "UniqueViolation", "UNIQUE constraint", "locked"))
            if not racing or attempt == 9:
                raise TuneAlphaError(
                    f"--storage {url!r} cannot be opened ({type(error).__name__}: {error}). Use sqlite:///PATH.db, a "
                    "journal file PATH.log, or postgresql://USER:PASSWORD@HOST/DB of a running server."
                ) from error
            time.sleep(0.5 + 0.5 * attempt)
            attempt += 1


def _storage_class() -> Any:
    """Optuna's RDBStorage whose heartbeats outlive a failed write.

    Optuna records heartbeats in a thread that dies at the first exception (SQLite's "database is locked" while the
    other worker writes, a dropped PostgreSQL connection). The trial then looks stale after the grace period, and another
    worker fails it although it is still training. Here a failed heartbeat is reported and the next one is tried.
    """
    from optuna.storages import RDBStorage

    class HeartbeatSurvivingRDBStorage(RDBStorage):
        def record_heartbeat(self, trial_id: int) -> None:
            try:
                super().record_heartbeat(trial_id)
            except Exception as error:  # the next heartbeat retries; a storage that stays down fails the trial itself
                print(
                    f"tune-alpha: a heartbeat of trial {trial_id} was not recorded ({type(error).__name__})", file=sys.stderr
                )

    return HeartbeatSurvivingRDBStorage


def _iqm(scores: Sequence[float]) -> float:
    from sb3_stabq.bench.aggregate import iqm

    return iqm(np.asarray(scores, dtype=float))


class AlphaObjective:
    """One trial: train every seed at the trial's alpha (``jobs`` at a time) and return their IQM."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.suite = Suite(
            name=args.study_name,
            envs=[args.env],
            seeds=list(range(args.seeds)),
            n_timesteps=args.n_timesteps,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            algorithms={},
            q_overestimation=None,
            score_bounds={},
            source="",
            checkpoint_freq=args.checkpoint_freq,
        )
        self.zoo_processes = _ZooProcesses()

    def runs(self, alpha: float) -> list[Run]:
        label = f"{self.args.algo}_alpha_{alpha:g}"
        return [Run(label, self.args.algo, self.args.env, seed, {"asymmetry": alpha}) for seed in self.suite.seeds]

    def __call__(self, trial: Any) -> float:
        import optuna

        if self.args.sampler == "grid" and "grid" not in trial.user_attrs:
            trial.study.stop()  # another worker popped the last alpha of the grid between our check and this trial
            raise optuna.TrialPruned("the grid is complete")
        alpha = trial.suggest_float("asymmetry", ALPHA_LOW, ALPHA_HIGH)
        runs = self.runs(alpha)
        trial.set_user_attr("budget", {"n_timesteps": self.args.n_timesteps, "eval_freq": self.args.eval_freq})
        trial.set_user_attr("run_dirs", [str(run.directory(self.args.results)) for run in runs])
        pool = concurrent.futures.ThreadPoolExecutor(max_workers=self.args.jobs)
        try:
            futures = {pool.submit(self._train, run): run for run in runs}
            reported = 0
            while True:
                done = [f for f in futures if f.done()]
                for future in done:
                    future.result()  # a failed run raises here: the trial fails (and is retried)
                reported = self._report_progress(trial, runs, reported)
                if len(done) == len(futures):
                    break
                time.sleep(POLL_S)
        except BaseException:  # pruned, failed, interrupted: stop the seeds still training
            self.zoo_processes.stop()
            raise
        finally:
            pool.shutdown(wait=True)
            self.zoo_processes = _ZooProcesses()
        scores = {
            run.seed: json.loads((run.directory(self.args.results) / DONE_FILE).read_text())["final_score"] for run in runs
        }
        for seed, score in scores.items():
            trial.set_user_attr(f"seed_{seed}", score)
        return _iqm(list(scores.values()))

    def _train(self, run: Run) -> None:
        """Train ``run`` unless it is finished; wait for it where another process is training it."""
        while True:
            outcome = execute(run, self.suite, self.args.results, self.zoo_processes, self.args.restart_lost)
            if outcome["status"] in ("done", "skipped"):
                return
            if outcome["status"] == "lost":
                raise RuntimeError(
                    f"{run.key} at alpha {run.hyperparams['asymmetry']}: its log ({outcome['log']}) says a checkpoint "
                    f"was written at step {outcome['step']}, but {outcome['checkpoints']} holds none; copy it back to "
                    "resume, or pass --restart-lost to train it again from step 0"
                )
            if outcome["status"] == "failed":
                raise RuntimeError(f"training {run.key} at alpha {run.hyperparams['asymmetry']} failed: see {outcome['log']}")
            if outcome["status"] in ("stopped", "interrupted"):  # the retried trial resumes it from its checkpoint
                raise RuntimeError(outcome["status"])
            time.sleep(POLL_S)  # busy: trained by another worker right now

    def _report_progress(self, trial: Any, runs: list[Run], reported: int) -> int:
        """Report the IQM at every evaluation step all seeds have reached; prune if the pruner says so."""
        import optuna

        curves = []
        for run in runs:
            try:  # the folder may be being created, or removed (a restarted run), as this reads it
                path = evaluations_file(run.directory(self.args.results))
                with np.load(path) as data:  # type: ignore[arg-type]
                    curves.append((data["timesteps"].copy(), data["results"].mean(axis=1)))
            except Exception:  # not written yet, or being written
                return reported
        common = min(len(timesteps) for timesteps, _ in curves)
        for index in range(reported, common):
            trial.report(_iqm([values[index] for _, values in curves]), int(curves[0][0][index]))
            if self.args.pruner == "median" and trial.should_prune():
                raise optuna.TrialPruned(f"IQM below the median of earlier trials at step {int(curves[0][0][index])}")
        return common


def _create_or_load(args: argparse.Namespace) -> Any:
    """The study, created by the first worker (which enqueues the grid) and loaded by the others."""
    import optuna

    storage = heartbeat_storage(args.storage, args.heartbeat)
    grid = parse_alphas(args.alphas) if args.alphas else list(TABLE_3_1_GRID)
    sampler = optuna.samplers.GridSampler({"asymmetry": grid}) if args.sampler == "grid" else optuna.samplers.TPESampler()
    pruner = optuna.pruners.MedianPruner(n_warmup_steps=0) if args.pruner == "median" else optuna.pruners.NopPruner()
    # what every trial trains with besides alpha: a worker whose zoo entry differs (other defaults) cannot join
    entry = {key: value for key, value in (zoo_hyperparams_entry(args.algo, args.env) or {}).items() if key != "asymmetry"}
    settings = {
        "algo": args.algo,
        "env": args.env,
        "seeds": args.seeds,
        "n_timesteps": args.n_timesteps,
        "sampler": args.sampler,
        "hyperparams": entry,
    }
    for _ in range(10):
        try:
            study = optuna.create_study(
                study_name=args.study_name, storage=storage, sampler=sampler, pruner=pruner, direction="maximize"
            )
        except optuna.exceptions.DuplicatedStudyError:
            study = optuna.load_study(study_name=args.study_name, storage=storage, sampler=sampler, pruner=pruner)
            break
        except Exception as error:  # SQLite: two workers creating the tables of a fresh file at once
            if "already exists" not in str(error) and "locked" not in str(error):
                raise TuneAlphaError(f"--storage {args.storage!r}: {error}") from error
            time.sleep(1.0)
            continue
        study.set_user_attr("settings", settings)
        if args.sampler == "grid":
            for alpha in grid:
                study.enqueue_trial({"asymmetry": alpha}, user_attrs={"grid": grid})
        study.set_user_attr("ready", True)
        return study
    else:
        raise TuneAlphaError(f"--storage {args.storage!r}: could not create or load study {args.study_name!r}")
    for _ in range(60):  # the creating worker may still be enqueuing the grid
        if study.user_attrs.get("ready"):
            break
        time.sleep(0.5)
        study = optuna.load_study(study_name=args.study_name, storage=storage, sampler=sampler, pruner=pruner)
    stored = study.user_attrs.get("settings")
    if stored is not None and not _same_study(stored, settings):
        before = "hyperparams" not in stored and not str(stored.get("algo")).endswith("_thesis")
        hint = f" (it trained the thesis' configuration: --algo {stored.get('algo')}_thesis)" if before else ""
        raise TuneAlphaError(
            f"study {args.study_name!r} was created with {stored}, this command asks for {settings}: use the same "
            f"--algo/--env/--seeds/--n-timesteps/--sampler and zoo entry to join it{hint}, or another --study-name "
            "for a new study."
        )
    return study


def _same_study(stored: dict[str, Any], settings: dict[str, Any]) -> bool:
    """Whether a worker with ``settings`` trains what the study's trials trained. A study created before studies
    recorded their zoo entry ran when every algorithm had the thesis' configuration: ``--algo X_thesis`` joins it."""
    if "hyperparams" not in stored:
        recorded = {key: value for key, value in settings.items() if key != "hyperparams"}
        return {**stored, "algo": f"{stored.get('algo')}_thesis"} == recorded
    return stored == settings


def _waiting(study: Any) -> int:
    import optuna

    return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)))


def tune(args: argparse.Namespace) -> Any:
    """Run (or join) the study; return it."""
    import optuna

    from sb3_stabq.zoo import register

    register()
    if zoo_hyperparams_entry(args.algo, args.env) is None:
        raise TuneAlphaError(
            f"hyperparams/{args.algo}.yml has no entry for {args.env}: add one (its other hyperparameters are the ones "
            "tune-alpha keeps fixed), or pick an environment that has one."
        )
    _check_box_actions(args.env)
    args.results = args.results or f"results/tune-alpha/{args.study_name}"
    study = _create_or_load(args)
    objective = AlphaObjective(args)

    retry = _retry_class()(max_retry=MAX_RETRY)

    finished = 0  # trials this worker ran to the end (an interrupted optimize() goes on with the rest of n_trials)

    def after_trial(study: Any, trial: Any) -> None:
        nonlocal finished
        finished += 1
        if trial.state == optuna.trial.TrialState.FAIL:
            retry(study, trial)  # the same alpha again (its finished seeds are kept)
        if args.sampler == "grid" and _waiting(study) == 0:
            study.stop()

    if args.sampler == "grid":
        _requeue_unfinished_grid(study)
        if _waiting(study) == 0:
            print(f"study {args.study_name}: every alpha of the grid is finished or being trained by another worker")
            return study
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    previous = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)  # a killed worker fails its trial on its way out
    try:
        while True:
            try:
                left = None if args.n_trials is None else args.n_trials - finished
                study.optimize(objective, n_trials=left, callbacks=[after_trial], catch=(RuntimeError,))
                break
            except (optuna.exceptions.UpdateFinishedTrialError, ValueError) as error:
                # Another worker took this worker's trial for stale and failed it: Optuna then refuses the trial's
                # report or its result. Its retry has the same alpha and resumes the seeds trained here, so go on
                # with the study rather than end this worker with a traceback.
                if not any(sign in str(error) for sign in TAKEN_OVER):
                    raise
                print(f"tune-alpha: {error} (another worker failed it as stale); going on", file=sys.stderr)
                if args.sampler == "grid":
                    _requeue_unfinished_grid(study)
                    if _waiting(study) == 0:
                        break
    finally:
        signal.signal(signal.SIGTERM, previous)
    return study


def _check_box_actions(env_id: str) -> None:
    """Alpha is a critic loss of continuous control: refuse an environment without a Box action space up front."""
    import gymnasium as gym

    try:
        env = gym.make(env_id)
    except gym.error.Error as error:
        raise TuneAlphaError(f"--env {env_id}: {error}") from error
    try:
        if not isinstance(env.action_space, gym.spaces.Box):
            raise TuneAlphaError(
                f"--env {env_id} has a {type(env.action_space).__name__} action space; TD2GN, AQL and SACLite need a "
                "Box (continuous) one: pick a continuous-control environment."
            )
    finally:
        env.close()


def _requeue_unfinished_grid(study: Any) -> None:
    """Enqueue again every alpha of the grid that has no finished, running or waiting trial (e.g. the trial of an
    interrupted worker failed, or was retried too often): a rerun of the same command completes the grid."""
    import optuna

    states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.RUNNING, optuna.trial.TrialState.WAITING)
    trials = study.get_trials(deepcopy=False)
    grid: list[float] = next((t.user_attrs["grid"] for t in trials if "grid" in t.user_attrs), [])
    taken = {
        t.params.get("asymmetry", t.system_attrs.get("fixed_params", {}).get("asymmetry")) for t in trials if t.state in states
    }
    for alpha in grid:
        if alpha not in taken:
            study.enqueue_trial({"asymmetry": alpha}, user_attrs={"grid": grid})


# ------------------------------------------------------------------------------------------------------------ report
def alpha_scores(study: Any) -> dict[float, list[float]]:
    """alpha -> the seeds' final scores, from the study's completed trials (a retried alpha counted once)."""
    import optuna

    scores: dict[float, list[float]] = {}
    for trial in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        seeds = sorted(
            (int(key.removeprefix("seed_")), value) for key, value in trial.user_attrs.items() if key.startswith("seed_")
        )
        scores.setdefault(trial.params["asymmetry"], [value for _, value in seeds])
    return dict(sorted(scores.items()))


def report_rows(scores: dict[float, list[float]], reps: int = 2000) -> list[dict[str, Any]]:
    """One row per alpha: IQM of the seeds' scores with its 95% bootstrap interval (seeds resampled)."""
    from sb3_stabq.bench.aggregate import iqm_interval

    rows = []
    for alpha, values in scores.items():
        point, low, high = iqm_interval(np.asarray(values)[:, None], reps=reps)
        rows.append({"alpha": alpha, "n_seeds": len(values), "iqm": point, "low": low, "high": high, "scores": values})
    return rows


def write_report(args: argparse.Namespace) -> Path:
    """summary.md, alpha.png, Optuna's plots and best_entry.yml in ``--output`` (default: the results folder)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna

    storage = heartbeat_storage(args.storage, args.heartbeat)
    try:
        study = optuna.load_study(study_name=args.study_name, storage=storage)
    except KeyError as error:
        raise TuneAlphaError(f"no study {args.study_name!r} in {args.storage}: check --study-name and --storage.") from error
    settings = study.user_attrs.get("settings", {})
    rows = report_rows(alpha_scores(study), reps=args.reps)
    if not rows:
        raise TuneAlphaError(f"study {args.study_name!r} has no completed trial yet: run `sb3-stabq tune-alpha` first.")
    output = Path(args.output or args.results or f"results/tune-alpha/{args.study_name}")
    output.mkdir(parents=True, exist_ok=True)
    best = max(rows, key=lambda row: row["iqm"])
    states = {state.name: len(study.get_trials(deepcopy=False, states=(state,))) for state in optuna.trial.TrialState}
    algo, env = settings.get("algo", "aql"), settings.get("env", "?")
    lines = [
        f"# tune-alpha study `{args.study_name}`: {algo} on {env}",
        "",
        f"Storage `{args.storage}`; settings {settings}; trials by state {states}.",
        "Score of a seed: mean return of its last evaluation; per alpha, the IQM over seeds and its 95% bootstrap",
        f"interval (seeds resampled, {args.reps} resamples). With fewer than 4 seeds the IQM is the mean.",
        "",
        "| alpha | seeds | IQM | 95% interval | seed scores |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        mark = " **(best)**" if row is best else ""
        scores = ", ".join(f"{value:.1f}" for value in row["scores"])
        interval = f"[{row['low']:.1f}, {row['high']:.1f}]"
        lines.append(f"| {row['alpha']:g} | {row['n_seeds']} | {row['iqm']:.1f}{mark} | {interval} | {scores} |")
    (output / "summary.md").write_text("\n".join(lines) + "\n")

    figure, axis = plt.subplots(figsize=(6, 4))
    alphas = [row["alpha"] for row in rows]
    points = np.array([row["iqm"] for row in rows])
    errors = np.array([[row["iqm"] - row["low"] for row in rows], [row["high"] - row["iqm"] for row in rows]])
    axis.errorbar(alphas, points, yerr=errors, marker="o", capsize=4)
    for row in rows:
        axis.scatter([row["alpha"]] * len(row["scores"]), row["scores"], color="gray", s=10, alpha=0.6)
    axis.set_xlabel("asymmetry alpha")
    axis.set_ylabel("final return (IQM over seeds, 95% CI)")
    axis.set_title(f"{algo} on {env}, {settings.get('n_timesteps', '?')} steps")
    figure.tight_layout()
    figure.savefig(output / "alpha.png", dpi=120)
    plt.close(figure)
    for name, plot in (
        ("slice", optuna.visualization.matplotlib.plot_slice),
        ("history", optuna.visualization.matplotlib.plot_optimization_history),
    ):
        try:
            plot(study)
            plt.gcf().savefig(output / f"optuna_{name}.png", dpi=100, bbox_inches="tight")
        except Exception as error:  # matplotlib visualizations are experimental in Optuna
            print(f"optuna {name} plot not written: {error}")
        finally:
            plt.close("all")

    from sb3_stabq.zoo import hyperparams_file

    entry = dict(zoo_hyperparams_entry(algo, env) or {})
    entry.pop("<<", None)
    entry["asymmetry"] = best["alpha"]
    stamp = datetime.date.today().isoformat()
    comment = (
        f"# {env}: asymmetry {best['alpha']:g} from `sb3-stabq tune-alpha` study {args.study_name!r} ({stamp}): "
        f"{best['n_seeds']} seeds x {settings.get('n_timesteps', '?')} steps per alpha, IQM {best['iqm']:.1f} "
        f"[{best['low']:.1f}, {best['high']:.1f}]; alphas tried: {', '.join(f'{a:g}' for a in alphas)}"
    )
    yaml_text = comment + "\n" + yaml.safe_dump({env: {k: _plain(v) for k, v in entry.items()}}, sort_keys=False)
    (output / "best_entry.yml").write_text(yaml_text)
    print((output / "summary.md").read_text())
    print(f"# paste into {hyperparams_file(algo)}:\n{yaml_text}")
    return output / "summary.md"


def _plain(value: Any) -> Any:
    """YAML-safe values (the zoo's entries hold strings such as ``dict(...)``, numbers and lists)."""
    if isinstance(value, float) and math.isfinite(value):
        return value
    if isinstance(value, (int, str, bool, list)) or value is None:
        return value
    return str(value)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algo", choices=TUNED_ALGOS, default="aql")
    parser.add_argument("--env", default=None, help="an environment with an entry in hyperparams/ALGO.yml")
    parser.add_argument("--storage", required=True, help="sqlite:///study.db, postgresql://..., or a journal file study.log")
    parser.add_argument("--study-name", required=True)
    parser.add_argument("--n-trials", type=int, default=None, help="trials this worker runs (default: until the grid is done)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per trial (0, 1, ...)")
    parser.add_argument("--sampler", choices=("grid", "tpe"), default="grid")
    parser.add_argument("--alphas", default=None, help="the grid (default table 3.1's: 0.1,0.2,0.4,0.5,0.6,0.7,0.9,0.99)")
    parser.add_argument("--n-timesteps", type=int, default=100_000)
    parser.add_argument("--eval-freq", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=DEFAULT_CHECKPOINT_FREQ,
        help="steps between the checkpoints an interrupted seed resumes from (0: none, it starts again)",
    )
    parser.add_argument(
        "--restart-lost",
        action="store_true",
        help="train again from step 0 the unfinished seeds whose checkpoints are gone (refused otherwise)",
    )
    parser.add_argument("--pruner", choices=("none", "median"), default="none")
    parser.add_argument("--jobs", type=int, default=1, help="seeds of a trial trained at a time (one thread each)")
    parser.add_argument("--results", default=None, help="folder of the training runs (default results/tune-alpha/STUDY)")
    parser.add_argument("--report", action="store_true", help="write the report of the study instead of training")
    parser.add_argument("--output", default=None, help="folder of the report (default: the results folder)")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap resamples of the report")
    parser.add_argument(
        "--heartbeat", type=int, default=HEARTBEAT_INTERVAL_S, help="seconds between heartbeats (SQLite/PostgreSQL)"
    )


def main(args: argparse.Namespace) -> None:
    if args.report:
        write_report(args)
        return
    if args.env is None:
        raise TuneAlphaError("--env is required to tune (e.g. --env Pendulum-v1)")
    if args.seeds < 1 or args.jobs < 1 or args.n_timesteps < 1 or args.eval_freq < 1:
        raise TuneAlphaError("--seeds, --jobs, --n-timesteps and --eval-freq must be positive")
    if args.checkpoint_freq < 0:
        raise TuneAlphaError(f"--checkpoint-freq {args.checkpoint_freq}: use a number of steps, or 0 for no checkpoints")
    if args.alphas:
        parse_alphas(args.alphas)
    if args.sampler == "tpe" and args.n_trials is None:
        raise TuneAlphaError("--sampler tpe needs --n-trials N (the grid sampler stops by itself)")
    tune(args)
