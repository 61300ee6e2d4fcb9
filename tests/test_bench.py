import json
import os
import pickle
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from in_process import run_main
from rl_zoo3.cli import main as rl_zoo3_main
from scipy import stats

from sb3_stabq.bench.aggregate import (
    final_score_table,
    interval_relation,
    iqm,
    iqm_interval,
    load_curves,
    runs_table,
    write_report,
)
from sb3_stabq.bench.runner import ATTEMPTS, CHECKPOINTS, KERNEL_CPU_FLAGS, has_checkpoint, train_command
from sb3_stabq.bench.suite import SuiteError, load_suite, parse_shard, parse_suite, shard
from sb3_stabq.cli import main as cli_main
from sb3_stabq.infra.resume import RESUMABLE_EXIT
from sb3_stabq.networks import native

VALID = {
    "envs": ["Pendulum-v1"],
    "seeds": 2,
    "budget": {"n_timesteps": 300, "eval_freq": 150, "eval_episodes": 2},
    "hyperparams": {"learning_starts": 100},
    "algorithms": {"TD2GN": {"algo": "td2gn"}, "TD3": {"algo": "td3"}},
}


def suite_text(**changes):
    return yaml.safe_dump({**VALID, **changes})


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"envs": []}, "'envs' must be a non-empty list"),
        ({"seeds": 0}, "'seeds' \\(a count\\) must be a positive integer"),
        ({"seeds": [1, 1]}, "repeats a seed"),
        ({"budget": {"n_timesteps": 100}}, "'budget' needs 'eval_freq'"),
        ({"budget": {"n_timesteps": 100, "eval_freq": 200}}, "no evaluation would run"),
        ({"budget": {"n_timesteps": 100, "eval_freq": 50, "episodes": 3}}, "unknown key\\(s\\) \\['episodes'\\] in 'budget'"),
        ({"budget": {"n_timesteps": 100, "eval_freq": 50, "checkpoint_freq": -1}}, "checkpoint_freq must be a number"),
        ({"algorithms": {}}, "'algorithms' must map labels"),
        ({"algorithms": {"X": {"algo": "nope"}}}, "'nope' is not an RL Zoo algorithm"),
        ({"algorithms": {"X": {"hyperparams": {}}}}, "needs 'algo'"),
        ({"algorithms": {"a/b": {"algo": "td3"}}}, "without '/'"),
        ({"algorithms": {"X": {"algo": "td3", "threads": 0}}}, "algorithms.X.threads must be a positive integer"),
        ({"score_bounds": {"Pendulum-v1": [1, 0]}}, "low < high"),
        ({"score_bounds": {"Hopper-v4": [0, 1]}}, "unknown key\\(s\\) \\['Hopper-v4'\\] in 'score_bounds'"),
        ({"typo": 1}, "unknown key\\(s\\) \\['typo'\\] in the suite"),
    ],
)
def test_bad_suites_say_what_to_change(changes, message):
    with pytest.raises(SuiteError, match=message):
        parse_suite(suite_text(**changes), "suite.yml", known_algos={"td2gn", "td3"})


def test_suite_runs_and_hyperparams():
    suite = parse_suite(suite_text(algorithms={"A": {"algo": "aql", "hyperparams": {"asymmetry": 0.7}}}), "s.yml")
    assert suite.name == "s" and suite.seeds == [0, 1] and suite.eval_episodes == 2
    assert [(run.label, run.seed) for run in suite.runs()] == [("A", 0), ("A", 1)]
    assert suite.runs()[0].hyperparams == {"learning_starts": 100, "asymmetry": 0.7}


def test_a_label_may_run_on_some_environments_with_overrides_for_one():
    algorithms = {
        "A": {"algo": "td2gn", "envs": ["Hopper-v4"], "hyperparams": {"tau": 0.02}},
        "B": {"algo": "td3", "env_hyperparams": {"Pendulum-v1": {"noise_std": 0.2, "learning_starts": 5}}},
    }
    suite = parse_suite(suite_text(envs=["Pendulum-v1", "Hopper-v4"], seeds=1, algorithms=algorithms), "s.yml")
    assert [run.key for run in suite.runs()] == ["B/Pendulum-v1/seed 0", "A/Hopper-v4/seed 0", "B/Hopper-v4/seed 0"]
    by_key = {run.key: run.hyperparams for run in suite.runs()}
    assert by_key["B/Pendulum-v1/seed 0"] == {"learning_starts": 5, "noise_std": 0.2}
    assert by_key["B/Hopper-v4/seed 0"] == {"learning_starts": 100}
    assert by_key["A/Hopper-v4/seed 0"] == {"learning_starts": 100, "tau": 0.02}
    assert [run.key for run in suite.runs(["A"])] == ["A/Hopper-v4/seed 0"]


def test_a_label_with_threads_trains_with_that_many_and_its_core_hours_count_them(tmp_path):
    algorithms = {"Big": {"algo": "td2gn", "threads": 2}, "TD3": {"algo": "td3"}}
    suite = parse_suite(suite_text(seeds=1, algorithms=algorithms), str(tmp_path / "suite.yml"))
    commands = {run.label: train_command(run, suite, tmp_path) for run in suite.runs()}
    assert commands["Big"][commands["Big"].index("--num-threads") + 1] == "2"
    assert commands["TD3"][commands["TD3"].index("--num-threads") + 1] == "1"
    for run in suite.runs():  # each trained for 1.5 h of wall-clock, in one attempt
        run.directory(tmp_path).mkdir(parents=True)
        (run.directory(tmp_path) / "run.json").write_text(json.dumps({"command": commands[run.label], "wall_s": 5400}))
    rows = {row.split(" | ")[0].strip("| "): row.split(" | ") for row in runs_table(suite, tmp_path).splitlines()[2:]}
    assert (rows["Big"][4], rows["Big"][5]) == ("1.50 h", "3.00")
    assert (rows["TD3"][4], rows["TD3"][5]) == ("1.50 h", "1.50")


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"algo": "td3", "envs": ["Hopper-v4"]}, "envs must be a non-empty list of the suite's envs"),
        ({"algo": "td3", "envs": []}, "envs must be a non-empty list"),
        ({"algo": "td3", "env_hyperparams": {"Hopper-v4": {"tau": 1}}}, "unknown key\\(s\\) \\['Hopper-v4'\\]"),
        ({"algo": "td3", "env_hyperparams": {"Pendulum-v1": 3}}, "env_hyperparams.Pendulum-v1 must be a mapping"),
    ],
)
def test_bad_environment_subsets_say_what_to_change(spec, message):
    with pytest.raises(SuiteError, match=message):
        parse_suite(suite_text(algorithms={"X": spec}), "s.yml")


def test_a_suite_extends_another_only_by_adding_runs():
    from sb3_stabq.bench.suite import extends

    old = parse_suite(suite_text(), "s.yml")
    added_label = parse_suite(suite_text(algorithms={**VALID["algorithms"], "C": {"algo": "aql"}}), "s.yml")
    added_seed = parse_suite(suite_text(seeds=3), "s.yml")
    changed = parse_suite(
        suite_text(algorithms={"TD2GN": {"algo": "td2gn", "hyperparams": {"tau": 1}}, "TD3": {"algo": "td3"}}), "s.yml"
    )
    longer = parse_suite(suite_text(budget={"n_timesteps": 600, "eval_freq": 150, "eval_episodes": 2}), "s.yml")
    assert extends(added_label, old) and extends(added_seed, old) and extends(old, old)
    assert not extends(changed, old) and not extends(longer, old) and not extends(old, added_label)


def test_results_folder_accepts_an_extended_suite_and_refuses_a_changed_one(tmp_path):
    from sb3_stabq.bench.runner import prepare_results

    old = parse_suite(suite_text(), "s.yml")
    prepare_results(old, tmp_path, ["sb3-stabq", "bench"])
    extended = parse_suite(suite_text(algorithms={**VALID["algorithms"], "C": {"algo": "aql"}}), "s.yml")
    prepare_results(extended, tmp_path, ["sb3-stabq", "bench"])
    assert (tmp_path / "suite.yml").read_text() == extended.source
    assert "replaced by an extension" in (tmp_path / "commands.txt").read_text()
    changed = parse_suite(suite_text(hyperparams={"learning_starts": 50}), "s.yml")
    with pytest.raises(SuiteError, match="changes the command of some of its runs"):
        prepare_results(changed, tmp_path, ["sb3-stabq", "bench"])


def test_code_version_is_this_checkouts_commit_and_says_whether_the_package_differs():
    from sb3_stabq.bench.runner import code_version

    root = Path(__file__).resolve().parent.parent
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no", "--", "sb3_stabq"], cwd=root, capture_output=True, text=True
    )
    assert code_version() == {"commit": head.stdout.strip(), "dirty": bool(status.stdout.strip())}


def test_bench_labels_filter_the_runs_and_refuse_unknown_ones(tmp_path, capsys):
    from sb3_stabq.cli import main

    path = tmp_path / "s.yml"
    path.write_text(suite_text())
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", str(path), "--results", str(tmp_path / "r"), "--dry-run", "--labels", "TD3"])
    assert exit_info.value.code == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in lines] == ["todo  TD3/Pendulum-v1/seed 0", "todo  TD3/Pendulum-v1/seed 1"]
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", str(path), "--dry-run", "--labels", "TD3,Nope"])
    assert exit_info.value.code == 2
    assert "['Nope'] not among the suite's labels" in capsys.readouterr().err


@pytest.mark.parametrize("count", [1, 2, 3, 5])
def test_shards_are_disjoint_and_cover_the_suite(count):
    runs = parse_suite(suite_text(seeds=5), "s.yml").runs()
    shards = [shard(runs, index, count) for index in range(1, count + 1)]
    assert sorted(run.key for part in shards for run in part) == sorted(run.key for run in runs)
    assert sum(len(part) for part in shards) == len(runs)


@pytest.mark.parametrize("text", ["2", "0/2", "3/2", "a/b"])
def test_bad_shard(text):
    with pytest.raises(SuiteError, match="shard"):
        parse_shard(text)


def test_committed_suites_parse():
    import rl_zoo3.utils

    from sb3_stabq.bench.runner import check_runnable
    from sb3_stabq.zoo import register

    register()
    folder = os.path.join(os.path.dirname(__file__), "..", "zoo_configs")
    names = sorted(name for name in os.listdir(folder) if name.endswith(".yml"))
    assert {"navigation.yml", "mujoco_small.yml", "dmc_small.yml", "asymmetry.yml"} <= set(names)
    for name in names:
        suite = load_suite(os.path.join(folder, name), known_algos=set(rl_zoo3.utils.ALGOS))
        check_runnable(suite)  # every env registered, every (algo, env) has a zoo YAML entry


def fake_results(tmp_path, finals, q=None, **changes):
    """A results folder as the runner writes it, with known final scores (label -> one score per seed)."""
    algorithms = {label: {"algo": "td2gn"} for label in finals}
    suite = parse_suite(
        suite_text(seeds=len(next(iter(finals.values()))), algorithms=algorithms, **changes), str(tmp_path / "suite.yml")
    )
    (tmp_path / "suite.yml").write_text(suite.source)
    for run in suite.runs():
        run_dir = run.directory(tmp_path)
        (run_dir / "td2gn" / "Pendulum-v1_1").mkdir(parents=True)
        final = finals[run.label][run.seed]
        results = np.array([[final - 100.0, final - 90.0], [final - 1.0, final + 1.0]])
        np.savez(run_dir / "td2gn" / "Pendulum-v1_1" / "evaluations.npz", timesteps=np.array([150, 300]), results=results)
        if q is not None:
            np.savez(run_dir / "q_overestimation.npz", timesteps=np.array([150, 300]),
                     q_start=np.full((2, 1), q[run.label][run.seed]), mc_return=np.zeros((2, 1)))  # fmt: skip
        (run_dir / "run.json").write_text(json.dumps({"evaluations": "td2gn/Pendulum-v1_1/evaluations.npz"}))
    return suite


def test_iqm_is_the_interquartile_mean():
    scores = np.array([0.0, 1.0, 2.0, 10.0])
    assert iqm(scores) == pytest.approx(1.5) == pytest.approx(stats.trim_mean(scores, 0.25))
    point, low, high = iqm_interval(scores, reps=500)
    assert point == pytest.approx(1.5) and low <= point <= high and low < high


def test_iqm_interval_is_the_stratified_bootstrap_whatever_the_global_random_state():
    scores = np.random.default_rng(3).normal(size=(6, 3)) * np.array([1.0, 10.0, 100.0])
    np.random.seed(1)
    first = iqm_interval(scores, reps=3000)
    np.random.seed(2)
    assert iqm_interval(scores, reps=3000) == first  # rliable's StratifiedBootstrap fails this: it draws from np.random
    rng = np.random.default_rng(123)  # the method written as loops: per task, resample the runs with replacement
    resampled = [
        stats.trim_mean(np.stack([scores[rng.integers(0, 6, 6), task] for task in range(3)], axis=1), 0.25, axis=None)
        for _ in range(10000)
    ]
    low, high = np.percentile(resampled, [2.5, 97.5])
    spread = np.ptp(resampled)
    assert first[0] == pytest.approx(stats.trim_mean(scores, 0.25, axis=None))
    assert first[1] == pytest.approx(low, abs=0.03 * spread) and first[2] == pytest.approx(high, abs=0.03 * spread)


def test_interval_relation_is_wholly_above_wholly_below_or_overlap():
    assert interval_relation((5.0, 4.0, 6.0), (2.0, 1.0, 3.9)) == "above"
    assert interval_relation((2.0, 1.0, 3.9), (5.0, 4.0, 6.0)) == "below"
    assert interval_relation((5.0, 4.0, 6.0), (3.0, 1.0, 4.0)) == "overlap"  # touching intervals overlap
    assert interval_relation((5.0, 4.0, 6.0), (5.0, 4.5, 5.5)) == "overlap"


def test_table_holds_iqm_per_env_and_normalized(tmp_path):
    suite = fake_results(tmp_path, {"A": [0.0, 1.0, 2.0, 10.0], "B": [-5.0, -5.0, -5.0, -5.0]})
    curves = load_curves(suite, tmp_path)
    assert curves[("A", "Pendulum-v1")].scores[:, -1].tolist() == [0.0, 1.0, 2.0, 10.0]
    table, estimates = final_score_table(suite, curves, reps=200)
    assert estimates["Pendulum-v1"]["A"][0] == pytest.approx(1.5)
    assert estimates["Pendulum-v1"]["B"][:3] == (-5.0, -5.0, -5.0)
    # normalized by the lowest (-5) and highest (10) final score in the environment: IQM of (1.5 + 5) / 15
    assert estimates["normalized"]["A"][0] == pytest.approx(iqm((np.array([0.0, 1.0, 2.0, 10.0]) + 5) / 15))
    assert "| Pendulum-v1 | **1.50 [" in table and "| -5.00 [-5.00, -5.00] |" in table


def test_report_writes_tables_and_plots(tmp_path):
    fake_results(tmp_path, {"A": [0.0, 1.0, 2.0], "B": [3.0, 4.0, 5.0]}, q={"A": [10.0, 20.0, 30.0], "B": [0.0, 1.0, 2.0]})
    summary = write_report(tmp_path, reps=200).read_text()
    assert "Q over-estimation" in summary and "| Pendulum-v1 | 20.00 [" in summary
    for image in ("learning_curves.png", "final_scores.png", "q_overestimation.png"):
        assert (tmp_path / image).read_bytes()[:4] == b"\x89PNG"


def test_report_flags_scores_outside_the_suites_bounds(tmp_path):
    fake_results(tmp_path, {"A": [0.0, 1.0, 2.0]}, score_bounds={"Pendulum-v1": [0.0, 1.5]})
    with pytest.warns(RuntimeWarning, match=r"Pendulum-v1 \(0 to 2\) leave the suite's score_bounds \[0, 1.5\]"):
        summary = write_report(tmp_path, reps=200).read_text()
    assert "**Warning: the final scores on Pendulum-v1" in summary
    (tmp_path / "inside").mkdir()
    fake_results(tmp_path / "inside", {"A": [0.0, 1.0, 2.0]}, score_bounds={"Pendulum-v1": [0.0, 2.0]})
    assert "Warning" not in write_report(tmp_path / "inside", reps=200).read_text()


def test_report_of_an_empty_folder_says_so(tmp_path):
    (tmp_path / "suite.yml").write_text(suite_text())
    with pytest.raises(FileNotFoundError, match="no finished runs"):
        write_report(tmp_path)


def bench(*args, cwd):
    """``sb3-stabq bench`` as a process: its runs train in zoo processes of their own."""
    return subprocess.run([sys.executable, "-m", "sb3_stabq.cli", "bench", *args], cwd=cwd, capture_output=True, text=True)


def bench_here(*args, cwd):
    """``sb3-stabq bench`` in this process, for the calls that train nothing (a dry run, a refusal)."""
    return run_main(cli_main, ["sb3-stabq", "bench", *args], cwd=cwd)


@pytest.mark.integration
def test_a_sigterm_while_the_finished_suites_report_is_written_waits_for_it(tmp_path):
    """Slurm's warning before a time limit can come while the shard that finished the suite writes its report: the
    report is written all the same and the shard exits 0 (nothing to resume), instead of dying without it."""
    fake_results(tmp_path, {"A": [0.0, 1.0, 2.0]})
    script = (
        "import os, signal, sys\n"
        "import sb3_stabq.cli as cli\n"
        "write = cli.write_reports\n"
        "def interrupted(results, reps=2000):\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    write(results, reps=200)\n"
        "cli.write_reports = interrupted\n"
        "sys.exit(cli.bench(sys.argv[1], sys.argv[2], 1, None, False, True))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "suite.yml"), str(tmp_path)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "summary.md").exists() and "report: " in done.stdout


def test_two_shards_that_finish_at_once_write_the_report_one_at_a_time(tmp_path, capsys):
    from sb3_stabq.bench.runner import claim
    from sb3_stabq.cli import write_final_report

    fake_results(tmp_path, {"A": [0.0, 1.0, 2.0]})
    with claim(tmp_path / "report") as claimed:  # another shard is writing it
        assert claimed
        write_final_report(str(tmp_path))
    assert "being written by another process" in capsys.readouterr().out and not (tmp_path / "summary.md").exists()


@pytest.mark.integration
def test_runner_trains_resumes_restarts_and_reports(tmp_path):
    suite_file = tmp_path / "tiny.yml"
    suite_file.write_text(suite_text(q_overestimation={"eval_freq": 150, "n_eval_episodes": 1}))
    results = tmp_path / "results"
    first = bench(str(suite_file), "--results", str(results), "--jobs", "2", cwd=tmp_path)
    assert first.returncode == 0, first.stdout + first.stderr
    suite = load_suite(suite_file)
    done = {run.key: run.directory(results) / "run.json" for run in suite.runs()}
    assert all(path.exists() for path in done.values()), first.stdout
    record = json.loads(next(iter(done.values())).read_text())
    evaluations = np.load(next(iter(done.values())).parent / record["evaluations"])
    assert evaluations["timesteps"].tolist() == [150, 300] and evaluations["results"].shape == (2, 2)
    for run in suite.runs():  # the diagnostic ran in every zoo run, TD3's included
        assert np.load(run.directory(results) / "q_overestimation.npz")["timesteps"].tolist() == [150, 300]
    assert "| Pendulum-v1 |" in (results / "summary.md").read_text()
    # The zoo's own plots read the runs through zoo/LABEL (one folder per label, every seed inside).
    zoo_plots = run_main(
        rl_zoo3_main,
        ["rl_zoo3", "all_plots", "-a", "td2gn", "td3", "-e", "Pendulum-v1", "-f", "zoo/TD2GN", "zoo/TD3",
         "-l", "TD2GN", "TD3", "--no-display", "-o", "scores"], cwd=results,
    )  # fmt: skip
    assert zoo_plots.returncode == 0, zoo_plots.stderr
    scores = pickle.loads((results / "scores.pkl").read_bytes())
    assert sorted(scores["Pendulum-v1"]) == ["TD2GN-TD2GN", "TD3-TD3"]
    assert len(scores["Pendulum-v1"]["TD3-TD3"]["last_evals"]) == 2  # both seeds
    # ... and the zoo's enjoy replays a run's final model through the same links (--exp-id N: seed N, N >= 1)
    enjoy = run_main(
        rl_zoo3_main,
        ["rl_zoo3", "enjoy", "--algo", "td2gn", "--env", "Pendulum-v1", "-f", "zoo/TD2GN", "--exp-id", "1",
         "-n", "300", "--no-render"], cwd=results,
    )  # fmt: skip
    assert enjoy.returncode == 0 and "Pendulum-v1_1/Pendulum-v1.zip" in enjoy.stdout, enjoy.stdout + enjoy.stderr

    # Resume: finished runs are not redone. An interrupted run (folder without run.json) restarts from scratch.
    stamps = {key: path.stat().st_mtime_ns for key, path in done.items()}
    interrupted = suite.runs()[1]
    done[interrupted.key].unlink()
    (interrupted.directory(results) / "partial-file").write_text("left by a killed run")
    second = bench(str(suite_file), "--results", str(results), cwd=tmp_path)
    assert second.returncode == 0, second.stdout + second.stderr
    assert f"done    {interrupted.key}" in second.stdout and "restarted an interrupted run" in second.stdout
    assert not (interrupted.directory(results) / "partial-file").exists()
    assert json.loads((interrupted.directory(results) / "run.json").read_text())["lost_attempts"] == 1  # on record
    assert all(path.stat().st_mtime_ns == stamps[key] for key, path in done.items() if key != interrupted.key)
    assert len((results / "commands.txt").read_text().splitlines()) == 2
    machines = json.loads((results / "machine.json").read_text())  # keyed by host, CPU and flags: one per machine
    (key, machine), *others = machines.items()
    assert key.startswith(f"{socket.gethostname()}, {machine['cpu']}, ") and not others
    assert set(machine["cpu_flags"].split()) <= set(KERNEL_CPU_FLAGS)
    assert ("avx512f" in machine["cpu_flags"].split()) == native._cpu_has_avx512()  # what picks the GroupNorm kernel
    first_attempt = json.loads((interrupted.directory(results) / ATTEMPTS).read_text().splitlines()[0])
    assert (first_attempt["cpu"], first_attempt["cpu_flags"]) == (machine["cpu"], machine["cpu_flags"])

    # Shards over the shared folder, and a different suite refused rather than mixed in.
    listed = [
        bench_here(str(suite_file), "--results", str(results), "--shard", f"{i}/2", "--dry-run", cwd=tmp_path) for i in (1, 2)
    ]
    lines = [line for out in listed for line in out.stdout.splitlines() if line.startswith("done  ")]
    assert len(lines) == 4 and len(set(lines)) == 4
    suite_file.write_text(suite_text(seeds=3))
    refused = bench_here(str(suite_file), "--results", str(results), cwd=tmp_path)
    assert refused.returncode == 2 and "holds the results of a different suite" in refused.stderr


def zoo_processes_of(results):
    """Live processes whose command line names ``results`` (the zoo runs of that results folder)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            command = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if "sb3_stabq.zoo" in command and str(results) in command:
            found.append(int(pid))
    return found


@pytest.mark.integration
@pytest.mark.parametrize("whom", ["group", "runner", "runner twice"])
def test_interrupt_stops_the_suite_and_keeps_nothing_half_done(tmp_path, whom):
    suite_file = tmp_path / "slow.yml"
    suite_file.write_text(suite_text(budget={"n_timesteps": 20000, "eval_freq": 400}, algorithms={"A": {"algo": "td2gn"}}))
    results = tmp_path / "results"
    command = [sys.executable, "-m", "sb3_stabq.cli", "bench", str(suite_file), "--results", str(results)]
    process = subprocess.Popen(
        command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        # A test run started in the background inherits SIGINT ignored, and that survives exec: restore it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    run_dirs = [run.directory(results) for run in load_suite(suite_file).runs()]
    deadline = time.time() + 300
    # Interrupt after the first evaluation: the zoo then saves the model and exits 0, which must not count as finished.
    while not list(run_dirs[0].glob("*/*/evaluations.npz")) and time.time() < deadline:
        time.sleep(0.5)
    if whom == "group":
        os.killpg(process.pid, signal.SIGINT)  # Ctrl-C in a terminal: the runner and its zoo process
    else:
        process.send_signal(signal.SIGTERM)  # the runner alone (kill PID, a batch scheduler): it must stop its zoo run
    if whom == "runner twice":  # a second signal while the zoo run writes its checkpoint must not cut that short
        time.sleep(0.5)
        process.send_signal(signal.SIGTERM)
    stdout, _ = process.communicate(timeout=180)
    assert process.returncode == RESUMABLE_EXIT  # "interrupted, resumable"
    assert "the same command resumes the suite" in stdout
    assert not (run_dirs[0] / "run.json").exists()
    assert has_checkpoint(run_dirs[0]), "the interrupted zoo run wrote no checkpoint"
    attempts = [json.loads(line) for line in (run_dirs[0] / ATTEMPTS).read_text().splitlines()]
    assert len(attempts) == 2 and "started" in attempts[0]  # the stopped attempt's end: its exit status and memory
    assert attempts[1]["returncode"] == RESUMABLE_EXIT and attempts[1]["max_rss_mib"] > 100, attempts
    assert not run_dirs[1].exists(), "a run was started after the interrupt"
    assert zoo_processes_of(results) == []


RESUMABLE = {
    "budget": {"n_timesteps": 2000, "eval_freq": 400, "eval_episodes": 2, "checkpoint_freq": 400},
    "seeds": [0],
    "hyperparams": {"learning_starts": 100, "policy_kwargs": "dict(net_arch=[32, 32])"},
    "algorithms": {"A": {"algo": "td2gn"}},
}


def wait_for_checkpoint(run_dir, at_least, process, deadline_s=300):
    """Wait until ``run_dir`` has a checkpoint of step ``at_least`` or later."""
    deadline = time.time() + deadline_s
    while time.time() < deadline and process.poll() is None:
        steps = [int(p.parent.name.removeprefix("step_")) for p in (run_dir / CHECKPOINTS).glob("step_*/MANIFEST.json")]
        if steps and max(steps) >= at_least:
            return max(steps)
        time.sleep(0.2)
    raise AssertionError(f"no checkpoint of step >= {at_least} in {run_dir} (runner exit code {process.poll()})")


def assert_resumed_whole(run_dir, log, killed, n_timesteps=2000, eval_freq=400):
    """The finished run has exactly its budget, each evaluation once at increasing steps, and its log says where it
    resumed."""
    record = json.loads((run_dir / "run.json").read_text())
    zoo_run = (run_dir / record["evaluations"]).parent
    with np.load(run_dir / record["evaluations"]) as evaluations:
        assert evaluations["timesteps"].tolist() == list(range(eval_freq, n_timesteps + 1, eval_freq))
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(zoo_run / f"{zoo_run.name.rsplit('_', 1)[0]}.zip")
    assert data["num_timesteps"] == n_timesteps
    import pandas as pd

    episodes = pd.read_csv(zoo_run / "0.monitor.csv", skiprows=1)  # Pendulum's 200-step episodes, each once
    assert (episodes["l"] == 200).all() and episodes["t"].is_monotonic_increasing
    # from a periodic checkpoint (at an episode's end) every step is in an episode; a signal's checkpoint is taken
    # mid-episode, and the resumed run drops that episode's steps (the run then ends within an episode)
    assert episodes["l"].sum() == n_timesteps if killed else episodes["l"].sum() > n_timesteps - 2 * 200
    resumed = [int(line.split()[3]) for line in log.read_text().splitlines() if line.startswith("Resumed from step")]
    assert len(resumed) == 1 and resumed[0] > 0, log.read_text()[-3000:]
    assert record["attempts"] == 2 and record["max_rss_mib"] > 100
    assert record["attempts_without_end"] == killed
    assert not (run_dir / CHECKPOINTS).exists(), "the finished run's checkpoints (its replay buffer) were kept"
    return resumed[0]


@pytest.mark.integration
def test_checkpoint_freq_from_the_command_line(tmp_path, capsys):
    from sb3_stabq.cli import main

    suite = tmp_path / "suite.yml"
    suite.write_text(suite_text(**RESUMABLE))
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", str(suite), "--results", str(tmp_path / "r"), "--dry-run", "--checkpoint-freq", "0"])
    assert exit_info.value.code == 0 and "ResumableTraining" not in capsys.readouterr().out  # 0: no checkpoints
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", str(suite), "--results", str(tmp_path / "r"), "--dry-run", "--checkpoint-freq", "700"])
    assert "'checkpoint_freq': 700" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", str(suite), "--results", str(tmp_path / "r"), "--checkpoint-freq", "-5"])
    assert exit_info.value.code == 2 and "--checkpoint-freq must be a number of steps" in capsys.readouterr().err


@pytest.mark.integration
def test_a_sigkilled_run_resumes_with_exactly_its_budget(tmp_path):
    suite_file = tmp_path / "resumable.yml"
    suite_file.write_text(suite_text(**RESUMABLE))
    results = tmp_path / "results"
    command = [sys.executable, "-m", "sb3_stabq.cli", "bench", str(suite_file), "--results", str(results)]
    run = load_suite(suite_file).runs()[0]
    process = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    checkpoint = wait_for_checkpoint(run.directory(results), 800, process)
    os.killpg(process.pid, signal.SIGKILL)  # the runner and its zoo run, with no time to write anything
    process.wait()
    second = bench(str(suite_file), "--results", str(results), cwd=tmp_path)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "(resumed from its checkpoint)" in second.stdout
    log = results / "logs" / "Pendulum-v1__A__seed_0.log"
    assert assert_resumed_whole(run.directory(results), log, killed=1) >= checkpoint


@pytest.mark.integration
def test_a_run_whose_checkpoints_are_gone_is_refused_and_restarted_only_on_request(tmp_path):
    """A new checkout (or another machine) has the run folder and its log but not the gitignored checkpoints: the
    runner must not start the run again from 0 on its own, and when asked to, it keeps the lost attempts' record."""
    suite_file = tmp_path / "resumable.yml"
    suite_file.write_text(suite_text(**RESUMABLE))
    results = tmp_path / "results"
    command = [sys.executable, "-m", "sb3_stabq.cli", "bench", str(suite_file), "--results", str(results)]
    run = load_suite(suite_file).runs()[0]
    run_dir = run.directory(results)
    process = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    checkpoint = wait_for_checkpoint(run_dir, 400, process)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    shutil.rmtree(run_dir / CHECKPOINTS)  # as a clone of the repository finds it
    attempts = (run_dir / ATTEMPTS).read_text()

    refused = bench_here(str(suite_file), "--results", str(results), cwd=tmp_path)
    assert refused.returncode == 1, refused.stdout + refused.stderr
    assert f"LOST    {run.key}" in refused.stdout and "--restart-lost" in refused.stdout
    lost_step = int(refused.stdout.split("a checkpoint was written at step ")[1].split(",")[0])
    assert lost_step >= checkpoint  # the newest one its log names
    assert (run_dir / ATTEMPTS).read_text() == attempts, "the refused run's folder was touched"

    restarted = bench(str(suite_file), "--results", str(results), "--restart-lost", cwd=tmp_path)
    assert restarted.returncode == 0, restarted.stdout + restarted.stderr
    record = json.loads((run_dir / "run.json").read_text())
    assert record["attempts"] == 1 and record["lost_attempts"] == 1  # the SIGKILLed start, kept on record
    assert (run_dir / "attempts_lost.jsonl").read_text() == attempts
    log = (results / "logs" / "Pendulum-v1__A__seed_0.log").read_text()
    assert "restarted from step 0; the progress to the checkpoint of step" in log
    assert not any(line.startswith("Resumed from step") for line in log.splitlines())


@pytest.mark.integration
def test_slurm_script_passes_sigterm_on_and_requeues_and_the_requeued_task_resumes(tmp_path):
    """The path of a preempted Slurm task, without Slurm: SIGTERM to the batch script (``--signal=B:TERM``), the runner
    and its zoo run checkpoint and exit 75, the script requeues its job; the requeued script resumes the run."""
    suite_file = tmp_path / "resumable.yml"
    suite_file.write_text(suite_text(**RESUMABLE))
    results = tmp_path / "results"
    fake_bin = tmp_path / "bin"
    fake_bin.mkdir()
    (fake_bin / "scontrol").write_text(f'#!/bin/sh\necho "$@" >> {tmp_path / "scontrol.calls"}\n')
    (fake_bin / "scontrol").chmod(0o755)
    environment = {
        **os.environ,
        "PATH": f"{fake_bin}:{Path(sys.executable).parent}:{os.environ['PATH']}",
        "SLURM_JOB_ID": "4242",
        "SLURM_CPUS_PER_TASK": "1",
    }
    script = Path(__file__).parents[1] / "benchmarks" / "tools" / "slurm" / "bench_array.sbatch"
    command = ["bash", str(script), str(suite_file), str(results)]
    run = load_suite(suite_file).runs()[0]
    first = subprocess.Popen(command, cwd=tmp_path, env=environment, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    wait_for_checkpoint(run.directory(results), 400, first)
    first.send_signal(signal.SIGTERM)  # to the batch script alone, as --signal=B:TERM does
    output = first.communicate(timeout=180)[0].decode()
    assert first.returncode == RESUMABLE_EXIT, output[-3000:]
    assert (tmp_path / "scontrol.calls").read_text().split() == ["requeue", "4242"]
    assert zoo_processes_of(results) == []
    log = results / "logs" / "Pendulum-v1__A__seed_0.log"
    assert "Stopped by signal 15" in log.read_text()
    requeued = subprocess.run(command, cwd=tmp_path, env=environment, capture_output=True, text=True, timeout=600)
    assert requeued.returncode == 0, requeued.stdout[-3000:] + requeued.stderr[-3000:]
    assert_resumed_whole(run.directory(results), log, killed=0)


@pytest.mark.parametrize(
    ("environ", "expected"),
    [
        ({}, "1/1"),
        (
            {
                "SLURM_ARRAY_TASK_ID": "3",
                "SLURM_ARRAY_TASK_MIN": "1",
                "SLURM_ARRAY_TASK_MAX": "4",
                "SLURM_ARRAY_TASK_COUNT": "4",
            },
            "3/4",
        ),
        (
            {
                "SLURM_ARRAY_TASK_ID": "0",
                "SLURM_ARRAY_TASK_MIN": "0",
                "SLURM_ARRAY_TASK_MAX": "2",
                "SLURM_ARRAY_TASK_COUNT": "3",
            },
            "1/3",
        ),
    ],
)
def test_shard_from_a_slurm_job_array(environ, expected):
    from sb3_stabq.bench.suite import shard_from_environment

    assert shard_from_environment(environ) == expected


def test_a_stepped_slurm_array_is_refused():
    from sb3_stabq.bench.suite import SuiteError, shard_from_environment

    environ = {
        "SLURM_ARRAY_TASK_ID": "2",
        "SLURM_ARRAY_TASK_MIN": "0",
        "SLURM_ARRAY_TASK_MAX": "4",
        "SLURM_ARRAY_TASK_COUNT": "3",
    }
    with pytest.raises(SuiteError, match="contiguous --array"):
        shard_from_environment({**environ, "SLURM_ARRAY_TASK_STEP": "2"})


def test_bench_dry_run_takes_its_shard_from_slurm(tmp_path, monkeypatch, capsys):
    from sb3_stabq.cli import main

    suite = tmp_path / "suite.yml"
    suite.write_text(
        "name: s\nenvs: [Pendulum-v1]\nseeds: 4\nbudget: {n_timesteps: 100, eval_freq: 50, eval_episodes: 1}\n"
        "algorithms:\n  TD2GN: {algo: td2gn}\n"
    )
    slurm = {
        "SLURM_ARRAY_TASK_ID": "2",
        "SLURM_ARRAY_TASK_MIN": "1",
        "SLURM_ARRAY_TASK_MAX": "2",
        "SLURM_ARRAY_TASK_COUNT": "2",
    }
    for key, value in slurm.items():
        monkeypatch.setenv(key, value)
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", str(suite), "--results", str(tmp_path / "r"), "--dry-run"])
    assert exit_info.value.code == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[1] for line in lines] == ["TD2GN/Pendulum-v1/seed", "TD2GN/Pendulum-v1/seed"]
    assert [line.split(":")[0].split()[-1] for line in lines] == ["1", "3"]  # seeds 1 and 3: every 2nd run from the 2nd


def _tool(name: str):
    """A script of benchmarks/tools, imported as a module."""
    import importlib.util

    path = Path(__file__).parents[1] / "benchmarks" / "tools" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_same_training_reports_every_tensor_that_is_not_bitwise_equal():
    """benchmarks/tools/same_training.py: equal state dicts give no line; a one-ulp change, a shape and a missing
    tensor each give one, naming the tensor."""
    import torch as th

    differences = _tool("same_training").differences
    a = {"w": th.ones(3), "b": th.zeros(2), "only_a": th.zeros(1)}
    assert differences(a, {k: v.clone() for k, v in a.items()}) == []
    b = {"w": th.nextafter(th.ones(3), th.full((3,), 2.0)), "b": th.zeros(3), "only_b": th.zeros(1)}
    lines = differences(a, b)
    assert len(lines) == 4
    assert any(line.startswith("w: largest difference 1.19e-07") for line in lines), lines
    assert "b: shapes (2,) and (3,)" in lines
    assert "only_a: only in the first" in lines and "only_b: only in the second" in lines


def test_stage_results_commits_only_the_checkpoint_a_run_resumes_from(tmp_path):
    """benchmarks/tools/stage_results.py: the records are staged, models and locks are not; of a run's checkpoints
    only the newest and the buffer chunks it lists are, without its copy of the best model, and the older one a past
    stop committed leaves the index (on disk the store keeps it); a clone of the commit resumes from that checkpoint;
    the sizes count what is added and what is removed."""
    from gymnasium import spaces
    from stable_baselines3.common.buffers import ReplayBuffer

    from sb3_stabq.infra.checkpoint import CheckpointStore

    tool = _tool("stage_results")
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    (tmp_path / ".gitignore").write_text("*.zip\n*.lock\nbenchmarks/results/**/checkpoints/\n")
    run = tmp_path / "benchmarks" / "results" / "suite" / "runs" / "Env" / "Label" / "seed_0"
    run.mkdir(parents=True)
    (run / "attempts.jsonl").write_text("{}\n")
    store, buffer = (
        CheckpointStore(run / "checkpoints", keep=2),
        ReplayBuffer(50, spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,))),
    )

    def write(folder, step):
        (folder / "model.zip").write_bytes(bytes(1000 * step))
        (folder / "0_best_model.zip").write_bytes(b"best")

    def checkpoint(step):
        for _ in range(5):
            buffer.add(np.ones((1, 3)), np.ones((1, 3)), np.ones((1, 2)), np.ones(1), np.zeros(1), [{}])
        store.save(step, lambda folder: write(folder, step), buffer, 5 * step)

    checkpoint(1)
    subprocess.run([*git, "add", "-A", "-f", "."], check=True)  # an earlier stop committed step 1
    subprocess.run([*git, "commit", "-q", "-m", "step 1"], check=True)
    checkpoint(2)
    checkpoint(3)  # the store keeps steps 2 and 3 on disk
    (run / "best_model.zip").write_bytes(b"model")
    run.with_name("seed_0.lock").write_text("")
    assert sorted(p.name for p in (run / "checkpoints").glob("step_*")) == ["step_2", "step_3"]

    kept = tool.stage(tmp_path / "benchmarks" / "results" / "suite")
    index = set(subprocess.run([*git, "ls-files"], capture_output=True, text=True, check=True).stdout.split())
    prefix = "benchmarks/results/suite/runs/Env/Label/seed_0/"
    expected = {f"{prefix}checkpoints/step_3/{name}" for name in ("model.zip", "MANIFEST.json")}
    expected |= {f"{prefix}checkpoints/buffer/{c['file']}" for c in store.latest().manifest["buffer_chunks"]}
    assert {str(p) for p in kept} == expected
    assert index == {".gitignore", f"{prefix}attempts.jsonl"} | expected
    raw = subprocess.run([*git, "diff", "--cached", "--raw", "--no-abbrev"], capture_output=True, text=True).stdout
    added, removed = tool.added_and_removed(tmp_path, raw)
    assert added >= 3000 and 1000 <= removed < 2000  # step 3's model is added, step 1's removed
    assert (run / "checkpoints" / "step_3" / "0_best_model.zip").is_file()  # unlisted, not deleted

    subprocess.run([*git, "commit", "-q", "-m", "step 3"], check=True)
    clone = tmp_path.parent / f"{tmp_path.name}_clone"
    subprocess.run(["git", "clone", "-q", str(tmp_path), str(clone)], check=True)
    resumed = CheckpointStore(clone / prefix / "checkpoints").latest()
    assert resumed is not None and resumed.step == 3 and set(resumed.manifest["files"]) == {"model.zip"}
    restored = ReplayBuffer(50, spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)))
    resumed.restore_buffer(restored)
    assert restored.pos == 15 and np.array_equal(restored.observations[:15], buffer.observations[:15])


def test_stage_results_counts_a_binary_file_added_and_removed_twice_as_text(tmp_path):
    """benchmarks/tools/stage_results.py: the diff text since a commit counts an incompressible file that one
    commit adds and a later one removes at least twice its size (base85 patches), and a staged change counts too."""
    import os

    tool = _tool("stage_results")
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    (tmp_path / "a.txt").write_text("a\n")
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "base"], check=True)
    base = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    assert tool.diff_text_bytes(tmp_path, base) == 0
    (tmp_path / "model.bin").write_bytes(os.urandom(20_000))
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "add"], check=True)
    once = tool.diff_text_bytes(tmp_path, base)
    assert 20_000 <= once < 30_000
    subprocess.run([*git, "rm", "-q", "model.bin"], check=True)  # staged, not committed
    assert tool.diff_text_bytes(tmp_path, base) >= 2 * 20_000


def test_lane_rate_counts_the_episodes_that_end_after_the_step(tmp_path):
    """benchmarks/tools/lane_rate.py: steps between the first and last episode ending after ``after``, over the
    Monitor time between them; fewer than two such episodes is an error that says so."""
    monitor = tmp_path / "0.monitor.csv"
    monitor.write_text('#{"t_start": 0}\nr,l,t\n1.0,100,10.0\n1.0,200,30.0\n1.0,300,50.0\n1.0,400,90.0\n')
    lane_rate = _tool("lane_rate").lane_rate
    assert lane_rate(monitor) == (100, 1000, 80.0)
    assert lane_rate(monitor, after=100) == (300, 1000, 60.0)
    with pytest.raises(SystemExit, match="fewer than two"):
        lane_rate(monitor, after=600)
