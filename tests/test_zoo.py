"""The RL Zoo integration, through the real ``rl_zoo3`` command line: in this process where the test is about
what a run does (``in_process.run_main``), in processes where it is about them (several workers on one study,
the start-up hook of a fresh interpreter)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import optuna
import pytest
import yaml
from in_process import run_main
from postgres import postgres_server, server_binaries
from rl_zoo3.cli import main as rl_zoo3_main

from sb3_stabq import SACLiteThesis, TD2GNThesis
from sb3_stabq.zoo.__main__ import main as sb3_stabq_zoo_main

BIN = Path(sys.executable).parent
RL_ZOO3 = str(BIN / "rl_zoo3")
QUIET = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1"}


def zoo(*args: str, cwd: Path) -> str:
    result = run_main(rl_zoo3_main, ["rl_zoo3", *args], cwd=cwd)
    assert result.returncode == 0, f"rl_zoo3 {' '.join(args)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result.stdout + result.stderr


def train(algo: str, env: str, cwd: Path, n: int = 300, *extra: str) -> str:
    return zoo("train", "--algo", algo, "--env", env, "-n", str(n), "--log-folder", "logs", "--eval-freq", "-1",
               "-params", "learning_starts:100", "batch_size:32", *extra, cwd=cwd)  # fmt: skip


@pytest.mark.integration
def test_train_then_enjoy_td2gn_on_pendulum(tmp_path):
    out = train("td2gn", "Pendulum-v1", tmp_path, 400)
    model = tmp_path / "logs" / "td2gn" / "Pendulum-v1_1" / "Pendulum-v1.zip"
    assert model.exists(), out
    config = yaml.unsafe_load((model.parent / "Pendulum-v1" / "config.yml").read_text())
    assert dict(config)["n_timesteps"] == 20000.0  # read from our hyperparams/td2gn.yml, then overridden by -n
    out = zoo("enjoy", "--algo", "td2gn", "--env", "Pendulum-v1", "-f", "logs", "-n", "200", "--no-render", cwd=tmp_path)
    assert "Mean reward" in out


@pytest.mark.integration
def test_train_aql_on_a_dmc_task(tmp_path):
    train("aql", "dm_control/cheetah-run-v0", tmp_path, 200)
    run = tmp_path / "logs" / "aql" / "dm_control-cheetah-run-v0_1"
    config = dict(yaml.unsafe_load((run / "dm_control-cheetah-run-v0" / "config.yml").read_text()))
    assert config["asymmetry"] == 0.5  # thesis table 3.1
    assert config["env_wrapper"] == "sb3_stabq.envs.dmc.FlattenFloat32Observation"
    assert (run / "dm_control-cheetah-run-v0.zip").exists()


@pytest.mark.integration
def test_train_td2gn_with_her_on_fetch_reach(tmp_path):
    # In the same install as the DMC test above (requirements/ci.txt: mujoco 3.11.0, dm-control 1.0.44).
    import mujoco

    train("td2gn", "FetchReach-v4", tmp_path, 300)
    run = tmp_path / "logs" / "td2gn" / "FetchReach-v4_1"
    config = dict(yaml.unsafe_load((run / "FetchReach-v4" / "config.yml").read_text()))
    assert config["replay_buffer_class"] == "HerReplayBuffer" and config["policy"] == "MultiInputPolicy"
    import gymnasium as gym

    from sb3_stabq import TD2GN
    from sb3_stabq.envs import register_optional_envs

    register_optional_envs()
    env = gym.make("FetchReach-v4")
    model = TD2GN.load(run / "FetchReach-v4.zip", env=env)  # HerReplayBuffer needs the env (as in SB3)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4,) and abs(action).max() <= 1
    assert tuple(int(v) for v in mujoco.__version__.split(".")[:2]) < (3, 12)


@pytest.mark.integration
def test_train_saclite_on_bipedal_walker(tmp_path):
    train("saclite", "BipedalWalker-v3", tmp_path, 200)
    assert (tmp_path / "logs" / "saclite" / "BipedalWalker-v3_1" / "BipedalWalker-v3.zip").exists()


@pytest.mark.integration
def test_humanoid_v4_entry_is_found(tmp_path):
    out = train("td2gn", "Humanoid-v4", tmp_path, 20)
    config = dict(yaml.unsafe_load((tmp_path / "logs/td2gn/Humanoid-v4_1/Humanoid-v4/config.yml").read_text()))
    assert config["n_timesteps"] == 1e6 and config["policy"] == "MlpPolicy"
    assert "default" not in out.lower().split("hyperparameters")[0]
    # The run's saved config shows the package's defaults it trained with (-params overrode two of them).
    assert (config["learning_rate"], config["gamma"], config["tau"], config["actor_noise"]) == (1e-3, 0.99, 0.02, 0.2)
    assert (config["learning_starts"], config["batch_size"]) == (100, 32)
    assert "net_arch=[256, 256]" in config["policy_kwargs"] and "critic_norm='group'" in config["policy_kwargs"]
    assert "actor_norm='group'" in config["policy_kwargs"]


@pytest.mark.integration
@pytest.mark.parametrize(("algo", "cls"), [("td2gn_thesis", TD2GNThesis), ("saclite_thesis", SACLiteThesis)])
def test_the_thesis_configuration_trains_under_its_own_name(tmp_path, algo, cls):
    train(algo, "Pendulum-v1", tmp_path, 300)
    run = tmp_path / "logs" / algo / "Pendulum-v1_1"
    config = dict(yaml.unsafe_load((run / "Pendulum-v1" / "config.yml").read_text()))
    assert (config["learning_rate"], config["tau"], config["learning_starts"]) == (3e-4, 0.005, 100)
    assert "actor_norm=None" in config["policy_kwargs"]
    model = cls.load(run / "Pendulum-v1.zip")
    assert model.lr_schedule(1.0) == 3e-4 and model.actor.actor_norm is None


def optimize_args(algo: str, storage: str, study: str, n_trials: int = 2) -> list[str]:
    return ["train", "--algo", algo, "--env", "Pendulum-v1", "-n", "300", "-params", "learning_starts:100",
            "-optimize", "--n-trials", str(n_trials), "--n-jobs", "1", "--sampler", "random", "--pruner", "none",
            "--eval-episodes", "1", "--n-evaluations", "1", "--storage", storage, "--study-name", study,
            "--log-folder", "logs"]  # fmt: skip


def run_workers(storage: str, study: str, cwd: Path, workers: int) -> None:
    """Create the study once (as ``optuna create-study`` does: two workers racing to create a fresh SQLite schema
    can collide), then start the workers together; each joins it (the zoo loads an existing study)."""
    from sb3_stabq.zoo.study import zoo_storage

    optuna.create_study(storage=zoo_storage(storage), study_name=study, direction="maximize")
    command = [RL_ZOO3, *optimize_args("aql", storage, study)]
    processes = [
        subprocess.Popen(command, cwd=cwd, env=QUIET, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for _ in range(workers)
    ]
    for process in processes:
        out, _ = process.communicate(timeout=600)
        assert process.returncode == 0, out[-3000:]


def completed_trials(storage, study: str) -> list[optuna.trial.FrozenTrial]:
    from sb3_stabq.zoo.study import zoo_storage

    trials = optuna.load_study(storage=zoo_storage(storage), study_name=study).trials
    return [trial for trial in trials if trial.state == optuna.trial.TrialState.COMPLETE]


@pytest.mark.integration
def test_optimize_aql_records_the_asymmetry_and_exports_a_yaml_entry(tmp_path):
    storage = f"sqlite:///{tmp_path / 'aql.db'}"
    zoo(*optimize_args("aql", storage, "aql-pendulum"), cwd=tmp_path)  # one worker: in this process
    trials = completed_trials(storage, "aql-pendulum")
    assert len(trials) == 2
    assert all(0.05 <= trial.params["asymmetry"] <= 0.99 for trial in trials)
    best = max(trials, key=lambda trial: trial.value)
    result = subprocess.run(
        [sys.executable, "-m", "sb3_stabq.zoo", "best-params", "--storage", storage, "--study-name", "aql-pendulum",
         "--algo", "aql", "--env", "Pendulum-v1"],
        env=QUIET, capture_output=True, text=True, check=True, timeout=120,
    )  # fmt: skip
    entry = yaml.safe_load(result.stdout)["Pendulum-v1"]
    assert entry["asymmetry"] == pytest.approx(best.params["asymmetry"])
    assert entry["policy"] == "MlpPolicy" and entry["n_timesteps"] == 20000.0
    assert entry["policy_kwargs"].startswith("dict(net_arch=")
    assert "could not register" not in result.stderr and "circular import" not in result.stderr, result.stderr


@pytest.mark.integration
@pytest.mark.parametrize("kind", ["sqlite", "journal"])
def test_two_workers_share_one_study(tmp_path, kind):
    storage = f"sqlite:///{tmp_path / 'shared.db'}" if kind == "sqlite" else str(tmp_path / "shared.log")
    run_workers(storage, "shared", tmp_path, workers=2)
    assert len(completed_trials(storage, "shared")) == 4


@pytest.mark.integration
def test_two_workers_share_one_study_on_postgresql(tmp_path):
    bin_dir = server_binaries()
    if bin_dir is None:
        pytest.skip("PostgreSQL server binaries (initdb, pg_ctl) are not installed: apt-get install postgresql")
    with postgres_server(bin_dir) as url:
        run_workers(url, "shared-pg", tmp_path, workers=2)
        assert len(completed_trials(url, "shared-pg")) == 4


def python(code: str, **env: str) -> str:
    result = subprocess.run([sys.executable, "-c", code], env={**QUIET, **env}, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout.strip()


def test_start_up_hook_is_installed_and_imports_nothing_heavy():
    out = python(
        "import sys; print(any(type(f).__name__ == 'ZooImportHook' for f in sys.meta_path), "
        "[m for m in ('torch', 'sb3_stabq', 'stable_baselines3', 'rl_zoo3', 'numpy') if m in sys.modules])"
    )
    assert out == "True []"


@pytest.mark.integration
def test_importing_rl_zoo3_registers_everything():
    out = python(
        "import rl_zoo3, rl_zoo3.hyperparams_opt as h; "
        "print(sorted(k for k in rl_zoo3.ALGOS if k in ('td2gn', 'aql', 'saclite')), "
        "all(k in h.HYPERPARAMS_SAMPLER and k in h.HYPERPARAMS_CONVERTER for k in ('td2gn', 'aql', 'saclite')))"
    )
    assert out == "['aql', 'saclite', 'td2gn'] True"


@pytest.mark.integration
def test_hook_can_be_turned_off():
    out = python("import rl_zoo3; print('td2gn' in rl_zoo3.ALGOS)", SB3_STABQ_ZOO_HOOK="0")
    assert out == "False"


def test_hyperparameter_files_cover_the_thesis_environments():
    from sb3_stabq.zoo import hyperparams_file

    for algo in ("td2gn", "aql", "saclite"):
        entries = yaml.safe_load(hyperparams_file(algo).read_text())
        thesis = entries.pop("thesis-defaults")  # the anchor the package's defaults merge
        assert (thesis["learning_starts"], thesis["batch_size"], thesis["tau"]) == (10000, 256, 0.005)
        assert thesis["learning_rate"] == 3e-4
        assert "actor_norm=None" in thesis["policy_kwargs"]
        entries.pop("package-defaults")
        assert all((entry["learning_rate"], entry["tau"]) == (1e-3, 0.02) for entry in entries.values())
        assert all("actor_norm='group'" in entry["policy_kwargs"] for entry in entries.values())
        for env in ("Pendulum-v1", "BipedalWalker-v3", "FetchReach-v4", "Navigation10D-v0", "dm_control/humanoid_CMU-run-v0"):
            assert env in entries, (algo, env)
        for name in ("HalfCheetah", "Hopper", "Walker2d", "Ant", "Humanoid"):
            assert f"{name}-v4" in entries and f"{name}-v5" in entries
        if algo == "aql":
            assert all(0 < entry["asymmetry"] < 1 for entry in entries.values())
            assert entries["dm_control/dog-run-v0"]["asymmetry"] == 0.7
        assert entries["FetchReach-v4"]["replay_buffer_class"] == "HerReplayBuffer"


def test_thesis_names_read_the_same_entries_on_the_thesis_configuration():
    from sb3_stabq.zoo import zoo_entries

    for algo in ("td2gn", "aql", "saclite"):
        package, thesis = zoo_entries(algo), zoo_entries(f"{algo}_thesis")
        assert set(package) == set(thesis) and len(package) > 30
        for env, entry in package.items():
            if env.endswith("-defaults"):
                continue
            assert (thesis[env]["learning_rate"], thesis[env]["tau"]) == (3e-4, 0.005), env
            assert thesis[env]["policy_kwargs"] == entry["policy_kwargs"].replace("actor_norm='group'", "actor_norm=None")
            levers = ("learning_rate", "tau", "policy_kwargs")
            same = {key: value for key, value in entry.items() if key not in levers}
            assert same == {key: value for key, value in thesis[env].items() if key not in levers}


@pytest.mark.integration
def test_zoo_start_up_is_quiet_and_registers_the_optional_environments():
    # Without PYTHONWARNINGS=ignore, as a user runs it: no GLFW DISPLAY warning, no Adroit notice.
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONWARNINGS", "DISPLAY")}
    result = subprocess.run([RL_ZOO3, "train", "--help"], env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "DISPLAY" not in result.stderr and "Adroit" not in result.stderr, result.stderr
    code = (
        "import rl_zoo3, gymnasium as gym; print('dm_control/walker-walk-v0' in gym.registry, 'FetchReach-v4' in gym.registry)"
    )
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert result.stdout.split() == ["True", "True"], result.stderr
    assert "DISPLAY" not in result.stderr and "Adroit" not in result.stderr, result.stderr


def failing_train(algo: str, env: str, cwd: Path, *more: str) -> str:
    """``rl_zoo3 train`` that must fail; its standard error."""
    command = ["rl_zoo3", "train", "--algo", algo, "--env", env, "-n", "10", "--log-folder", "logs", *more]
    result = run_main(rl_zoo3_main, command, cwd=cwd)
    assert result.returncode != 0
    return result.stderr


@pytest.mark.integration
def test_a_discrete_action_env_gets_a_message_that_says_so(tmp_path):
    stderr = failing_train("td2gn", "CartPole-v1", tmp_path)
    assert "td2gn needs a continuous (Box) action space, and CartPole-v1 has Discrete(2)" in stderr


@pytest.mark.integration
def test_a_yaml_without_the_env_or_a_default_says_how_to_add_one(tmp_path):
    (tmp_path / "own.yml").write_text("Pendulum-v1:\n  n_timesteps: 100\n  policy: 'MlpPolicy'\n")
    stderr = failing_train("td2gn", "MountainCarContinuous-v0", tmp_path, "--conf-file", "own.yml")
    assert "Hyperparameters not found for td2gn-MountainCarContinuous-v0" in stderr
    assert "add an entry for MountainCarContinuous-v0 (or a `default` one)" in stderr


@pytest.mark.integration
@pytest.mark.parametrize("algo", ["td2gn", "aql", "saclite"])
def test_an_environment_without_an_entry_trains_from_the_default_entry(algo, tmp_path):
    """MountainCarContinuous-v0 has no entry in our YAML files: the zoo uses their `default` (the thesis' one
    configuration); a Discrete action space is still refused."""
    train = ["sb3_stabq.zoo", "train", "--algo", algo, "-n", "300", "-f", str(tmp_path)]
    finished = run_main(
        sb3_stabq_zoo_main,
        [*train, "--env", "MountainCarContinuous-v0", "-params", "learning_starts:100", "--eval-freq", "-1"],
    )
    assert finished.returncode == 0, finished.stderr[-2000:]
    assert "Using 'default' hyperparameters" in finished.stdout
    assert (tmp_path / algo / "MountainCarContinuous-v0_1" / "MountainCarContinuous-v0.zip").exists()
    refused = run_main(sb3_stabq_zoo_main, [*train, "--env", "CartPole-v1"])
    assert refused.returncode != 0 and "Box" in refused.stderr


def test_the_zoo_package_does_not_import_the_bench_package():
    """bench/ (suites, tune-alpha) builds on zoo/ (registration, samplers); the arrows go one way."""
    import ast

    folder = Path(__file__).parents[1] / "sb3_stabq" / "zoo"
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            names += [alias.name for alias in node.names] if isinstance(node, ast.Import) else []
            assert not any(name.startswith("sb3_stabq.bench") for name in names), f"{path.name} imports {names}"
