"""``sb3-stabq tune-alpha``: workers sharing one study, the grid covered once, interruption, the report's numbers."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import optuna
import pytest
import scipy.stats
from postgres import postgres_server, server_binaries

from sb3_stabq.bench.tune_alpha import TuneAlphaError, alpha_scores, parse_alphas, report_rows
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


def _check_complete_study(storage: str, study_name: str, results) -> None:
    study = optuna.load_study(study_name=study_name, storage=storage)
    complete = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    alphas = sorted(trial.params["asymmetry"] for trial in complete)
    assert alphas == parse_alphas(GRID)  # every alpha of the grid, each once
    for trial in complete:
        assert {"seed_0", "seed_1"} <= set(trial.user_attrs)
        assert trial.value == pytest.approx(np.mean([trial.user_attrs["seed_0"], trial.user_attrs["seed_1"]]))
    assert len(list((results / "logs").glob("*.log"))) == 6  # 3 alphas x 2 seeds, one log each


def _run_two_workers(storage: str, study: str, results) -> None:
    workers = [
        subprocess.Popen(_command(storage, study, results), stdout=subprocess.PIPE, stderr=subprocess.STDOUT) for _ in range(2)
    ]
    for worker in workers:
        output, _ = worker.communicate(timeout=600)
        assert worker.returncode == 0, output.decode()[-3000:]
    for log in (results / "logs").glob("*.log"):
        assert log.read_text().count("\n=== ") == 1, f"{log.name} was trained twice"


def test_two_workers_share_one_sqlite_study(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    # no study and no tables yet: the two workers race to create them
    _run_two_workers(storage, "aql-pendulum", tmp_path / "runs")
    _check_complete_study(storage, "aql-pendulum", tmp_path / "runs")


def test_two_workers_share_one_postgresql_study(tmp_path):
    bin_dir = server_binaries()
    if bin_dir is None:
        pytest.skip("PostgreSQL server binaries (initdb, pg_ctl) are not installed: apt-get install postgresql")
    with postgres_server(bin_dir) as url:
        _run_two_workers(url, "aql-pendulum", tmp_path / "runs")
        _check_complete_study(url, "aql-pendulum", tmp_path / "runs")


def test_a_killed_worker_leaves_a_study_that_the_rerun_completes(tmp_path):
    storage, results = f"sqlite:///{tmp_path / 'study.db'}", tmp_path / "runs"
    command = _command(storage, "killed", results, "--heartbeat", "1")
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
    _check_complete_study(storage, "killed", results)
    finished = subprocess.run(command, capture_output=True, text=True, timeout=120)  # a third call trains nothing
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
