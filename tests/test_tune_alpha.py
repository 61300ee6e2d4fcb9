"""``sb3-stabq tune-alpha``: workers sharing one study, the grid covered once, interruption, the report's numbers."""

import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import numpy as np
import optuna
import pytest
import scipy.stats
from in_process import run_main
from optuna.storages._heartbeat import HeartbeatThread
from postgres import postgres_server, server_binaries

from sb3_stabq.bench.tune_alpha import (
    TuneAlphaError,
    _same_study,
    alpha_scores,
    heartbeat_storage,
    parse_alphas,
    report_rows,
)
from sb3_stabq.cli import main as cli_main

GRID = "0.3,0.6,0.9"
# Pendulum's AQL entry learns from step 1000: these runs only collect, which is all the bookkeeping needs.
BUDGET = ["--n-timesteps", "200", "--eval-freq", "100", "--eval-episodes", "1"]


def _command(storage: str, study: str, results, *extra: str) -> list[str]:
    return [
        sys.executable, "-m", "sb3_stabq.cli", "tune-alpha", "--algo", "aql", "--env", "Pendulum-v1",
        "--storage", storage, "--study-name", study, "--seeds", "2", "--sampler", "grid", "--alphas", GRID,
        "--results", str(results), *BUDGET, *extra,
    ]  # fmt: skip


def _check_complete_study(storage: str, study_name: str, results, seeds: int = 2) -> None:
    study = optuna.load_study(study_name=study_name, storage=storage)
    complete = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    alphas = sorted(trial.params["asymmetry"] for trial in complete)
    assert alphas == parse_alphas(GRID)  # every alpha of the grid, each once
    for trial in complete:
        scores = [trial.user_attrs[f"seed_{seed}"] for seed in range(seeds)]
        assert trial.value == pytest.approx(np.mean(scores))
    assert len(list((results / "logs").glob("*.log"))) == 3 * seeds  # 3 alphas x the seeds, one log each


def _run_two_workers(storage: str, study: str, results) -> None:
    workers = [
        subprocess.Popen(_command(storage, study, results), stdout=subprocess.PIPE, stderr=subprocess.STDOUT) for _ in range(2)
    ]
    for worker in workers:
        output, _ = worker.communicate(timeout=600)
        assert worker.returncode == 0, output.decode()[-3000:]
    for log in (results / "logs").glob("*.log"):
        assert log.read_text().count("\n=== ") == 1, f"{log.name} was trained twice"


@pytest.mark.integration
def test_two_workers_share_one_sqlite_study(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    # no study and no tables yet: the two workers race to create them
    _run_two_workers(storage, "aql-pendulum", tmp_path / "runs")
    _check_complete_study(storage, "aql-pendulum", tmp_path / "runs")


@pytest.mark.integration
def test_two_workers_share_one_postgresql_study(tmp_path):
    bin_dir = server_binaries()
    if bin_dir is None:
        pytest.skip("PostgreSQL server binaries (initdb, pg_ctl) are not installed: apt-get install postgresql")
    with postgres_server(bin_dir) as url:
        _run_two_workers(url, "aql-pendulum", tmp_path / "runs")
        _check_complete_study(url, "aql-pendulum", tmp_path / "runs")


@pytest.mark.integration
@pytest.mark.filterwarnings("ignore:Heartbeat of storage is supposed to be used with Study.optimize")
def test_a_heartbeat_waits_out_another_workers_write_and_survives_a_failed_one(tmp_path, monkeypatch):
    path = tmp_path / "study.db"
    storage = heartbeat_storage(f"sqlite:///{path}", heartbeat_s=1)
    study = optuna.create_study(storage=storage, study_name="beats")
    trial_id = study.ask()._trial_id
    # another worker holds the write lock for 6 s, longer than SQLite's default wait of 5 s
    writer = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
    writer.execute("BEGIN EXCLUSIVE")
    threading.Timer(6.0, writer.execute, args=("COMMIT",)).start()
    started = time.time()
    storage.record_heartbeat(trial_id)
    assert time.time() - started >= 5.5 and storage._get_stale_trial_ids(study._study_id) == []
    # a write that fails anyway (here: the first one) does not end the heartbeats, which Optuna's thread would
    calls = []
    record = optuna.storages.RDBStorage.record_heartbeat

    def fails_once(self, trial_id):
        calls.append(time.time())
        if len(calls) == 1:
            raise optuna.exceptions.StorageInternalError("database is locked")
        record(self, trial_id)

    monkeypatch.setattr(optuna.storages.RDBStorage, "record_heartbeat", fails_once)
    beats = HeartbeatThread(trial_id, storage)
    beats.start()
    time.sleep(3.5)  # heartbeats at 0, 1, 2 and 3 s: a margin on a loaded machine
    beats.join()
    assert len(calls) >= 3


@pytest.mark.integration
def test_a_worker_whose_trial_another_worker_failed_goes_on_and_completes_the_grid(tmp_path):
    storage, results = f"sqlite:///{tmp_path / 'study.db'}", tmp_path / "runs"
    command = _command(storage, "failed-under-it", results, "--alphas", "0.3,0.6", "--seeds", "1")
    worker = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline:  # fail its first trial while it trains, as another worker's stale sweep would
        try:
            study = optuna.load_study(study_name="failed-under-it", storage=heartbeat_storage(storage))  # waits out locks
            running = study.get_trials(states=(optuna.trial.TrialState.RUNNING,))
        except Exception:  # the worker is still creating the study
            running = []
        if running:
            study._storage.set_trial_state_values(running[0]._trial_id, state=optuna.trial.TrialState.FAIL)
            break
        time.sleep(0.1)
    output, errors = worker.communicate(timeout=600)
    assert worker.returncode == 0, output[-2000:] + errors[-2000:]
    assert "another worker failed it as stale" in errors
    study = optuna.load_study(study_name="failed-under-it", storage=storage)
    complete = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert sorted(trial.params["asymmetry"] for trial in complete) == [0.3, 0.6]
    assert len(list((results / "logs").glob("*.log"))) == 2  # 2 alphas x 1 seed


@pytest.mark.integration
def test_a_killed_worker_leaves_a_study_that_the_rerun_completes(tmp_path):
    storage, results = f"sqlite:///{tmp_path / 'study.db'}", tmp_path / "runs"
    command = _command(storage, "killed", results, "--heartbeat", "1", "--seeds", "1")
    worker = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not list(results.glob("runs/*/*/seed_0/*/*")) and time.time() < deadline:  # the first run is training
        time.sleep(0.2)
    os.kill(worker.pid, signal.SIGKILL)
    worker.wait()
    study = optuna.load_study(study_name="killed", storage=storage)
    assert [t.state for t in study.get_trials()].count(optuna.trial.TrialState.RUNNING) == 1
    time.sleep(5)  # past the grace period of 4 heartbeats: the trial is stale
    rerun = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stdout[-2000:] + rerun.stderr[-2000:]
    study = optuna.load_study(study_name="killed", storage=storage)
    states = [t.state for t in study.get_trials()]
    assert states.count(optuna.trial.TrialState.FAIL) == 1 and optuna.trial.TrialState.RUNNING not in states
    _check_complete_study(storage, "killed", results, seeds=1)
    finished = run_main(cli_main, ["sb3-stabq", *command[3:]])  # a third call trains nothing: in this process
    assert "every alpha of the grid is finished" in finished.stdout


def test_report_numbers_equal_their_formulas(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = optuna.create_study(study_name="stored", storage=storage, direction="maximize")
    study.set_user_attr("settings", {"algo": "aql", "env": "Pendulum-v1", "seeds": 8, "n_timesteps": 1000, "sampler": "grid"})
    rng = np.random.default_rng(0)
    # 8 seeds: with 5 the bootstrap IQMs are lumpy, and a percentile can jump by a tenth of the spread between draws
    stored = {0.3: rng.normal(-900, 200, 8), 0.6: rng.normal(-300, 50, 8)}
    distribution = optuna.distributions.FloatDistribution(0.001, 0.999)
    for alpha, scores in stored.items():
        attrs = {f"seed_{seed}": float(score) for seed, score in enumerate(scores)}
        study.add_trial(
            optuna.trial.create_trial(
                params={"asymmetry": alpha}, distributions={"asymmetry": distribution}, value=0.0, user_attrs=attrs
            )
        )
    rows = {row["alpha"]: row for row in report_rows(alpha_scores(study), reps=4000)}
    for alpha, scores in stored.items():
        row = rows[alpha]
        assert row["iqm"] == pytest.approx(scipy.stats.trim_mean(scores, 0.25))
        resampled = rng.choice(scores, size=(20000, len(scores)), replace=True)
        low, high = np.percentile(scipy.stats.trim_mean(resampled, 0.25, axis=1), [2.5, 97.5])
        spread = scores.max() - scores.min()
        assert row["low"] == pytest.approx(low, abs=0.05 * spread) and row["high"] == pytest.approx(high, abs=0.05 * spread)
    cli_main(["tune-alpha", "--report", "--storage", storage, "--study-name", "stored", "--output", str(tmp_path / "report")])
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert f"| 0.6 | 8 | {rows[0.6]['iqm']:.1f} **(best)** |" in summary
    assert (tmp_path / "report" / "alpha.png").stat().st_size > 0
    entry = (tmp_path / "report" / "best_entry.yml").read_text()
    assert entry.startswith("# Pendulum-v1: asymmetry 0.6 from `sb3-stabq tune-alpha` study 'stored'")
    assert "asymmetry: 0.6" in entry and "learning_starts: 1000" in entry


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--alphas", "0.2,1.0"], "must lie in"),
        (["--alphas", "0,0.5"], "must lie in"),
        (["--alphas", "0.2,x"], "comma-separated numbers"),
        (["--env", "CartPole-v1"], "has a Discrete action space"),
        (["--storage", "postgresql://nobody@127.0.0.1:9/none"], "cannot be opened"),
        (["--sampler", "tpe"], "needs --n-trials"),
        (["--checkpoint-freq", "-1"], "--checkpoint-freq -1: use a number of steps, or 0"),
    ],
)
def test_bad_input_says_what_to_change(arguments, message, tmp_path, capsys):
    base = {"--env": "Pendulum-v1", "--storage": f"sqlite:///{tmp_path / 's.db'}", "--study-name": "s"}
    for key, value in zip(arguments[::2], arguments[1::2], strict=True):
        base[key] = value
    argv = ["tune-alpha", "--algo", "aql", *[item for pair in base.items() for item in pair]]
    with pytest.raises(SystemExit) as exit_info:
        cli_main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_parse_alphas_rejects_repeats():
    with pytest.raises(TuneAlphaError, match="repeats"):
        parse_alphas("0.5,0.5")


def test_a_study_of_before_the_defaults_changed_is_joined_only_by_the_thesis_name(tmp_path, capsys):
    storage = f"sqlite:///{tmp_path / 'old.db'}"
    study = optuna.create_study(study_name="old", storage=storage, direction="maximize")
    old = {"algo": "aql", "env": "Pendulum-v1", "seeds": 2, "n_timesteps": 200, "sampler": "grid"}  # no zoo entry
    study.set_user_attr("settings", old)
    study.set_user_attr("ready", True)
    argv = ["tune-alpha", "--algo", "aql", "--env", "Pendulum-v1", "--storage", storage, "--study-name", "old",
            "--seeds", "2", "--sampler", "grid", "--alphas", GRID, "--results", str(tmp_path / "r"), *BUDGET]  # fmt: skip
    with pytest.raises(SystemExit) as exit_info:
        cli_main(argv)
    assert exit_info.value.code == 2
    assert "--algo aql_thesis" in capsys.readouterr().err
    assert _same_study(old, {**old, "algo": "aql_thesis", "hyperparams": {"learning_rate": 3e-4}})
    assert not _same_study(old, {**old, "hyperparams": {"learning_rate": 1e-3}})
    new = {**old, "hyperparams": {"learning_rate": 1e-3}}
    assert _same_study(new, dict(new)) and not _same_study(new, {**new, "hyperparams": {"learning_rate": 3e-4}})
