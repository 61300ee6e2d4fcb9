# Adapted from rl_zoo3 2.9.2, tests/test_train.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-rl-baselines3-zoo in this folder.
# Changes: our algorithms stand in for the zoo's (td2gn, aql, saclite for SAC/TD3/DDPG; the on-policy and discrete
# experiments are left out); every change is commented with "sb3_stabq:". Left out: test_parallel_train
# (ParallelTrainCallback accepts only SAC and TQC) and test_gym_packages (its dummy package is not in the sdist).
import os
from pathlib import Path

import pytest

from .common import SMALL, TRAIN, _assert_eq, call

# sb3_stabq: the RL Zoo's own tests, end-to-end zoo runs (in this process; see common.py): the integration tier
pytestmark = pytest.mark.integration

AQL_YAML = Path(__file__).parents[2] / "hyperparams" / "aql.yml"  # sb3_stabq: ours, by absolute path

N_STEPS = 100

# sb3_stabq: our three algorithms on the zoo's continuous task, from our YAML files' Pendulum-v1 entries
experiments = {f"{algo}-Pendulum-v1": (algo, "Pendulum-v1") for algo in ("td2gn", "aql", "saclite")}
# sb3_stabq: BipedalWalkerHardcore-v3 (the zoo's VecNormalize/frame-stack case) has no entry of ours: our `default`
experiments["td2gn-BipedalWalkerHardcore-v3"] = ("td2gn", "BipedalWalkerHardcore-v3")


@pytest.mark.parametrize("experiment", experiments.keys())
def test_train(tmp_path, experiment):
    algo, env_id = experiments[experiment]

    cmd = f"{TRAIN} -n {N_STEPS} --algo {algo} --env {env_id} --log-folder {tmp_path} -params {SMALL}"
    return_code = call(cmd)
    _assert_eq(return_code, 0)


def test_continue_training(tmp_path):
    # sb3_stabq: no rl-trained-agents of ours: train one first, then continue it with -i
    algo, env_id = "td2gn", "Pendulum-v1"
    cmd = f"{TRAIN} -n {N_STEPS} --algo {algo} --env {env_id} --log-folder {tmp_path} -params {SMALL}"
    _assert_eq(call(cmd), 0)
    cmd += f" -i {tmp_path}/{algo}/{env_id}_1/{env_id}.zip"
    return_code = call(cmd)
    _assert_eq(return_code, 0)
    assert os.path.isfile(os.path.join(tmp_path, f"{algo}/{env_id}_2/{env_id}.zip"))


# sb3_stabq: sac -> saclite and td2gn
@pytest.mark.parametrize("algo", ["saclite", "td2gn"])
def test_save_load_replay_buffer(tmp_path, algo):
    env_id = "Pendulum-v1"
    cmd = (
        f"{TRAIN} -n {N_STEPS} --algo {algo} --env {env_id} --log-folder {tmp_path} "
        f"--save-replay-buffer -params buffer_size:1000 {SMALL} --env-kwargs g:8.0 --eval-env-kwargs g:5.0 "
    )
    return_code = call(cmd)
    _assert_eq(return_code, 0)

    assert os.path.isfile(os.path.join(tmp_path, f"{algo}/Pendulum-v1_1/replay_buffer.pkl"))

    saved_model = os.path.join(tmp_path, f"{algo}/Pendulum-v1_1/Pendulum-v1.zip")
    cmd += f"-i {saved_model}"

    return_code = call(cmd)
    _assert_eq(return_code, 0)


def test_custom_yaml(tmp_path):
    # sb3_stabq: td2gn trained with AQL's hyperparameters (one critic, alpha 0.6) and a custom policy path
    cmd = (
        f"{TRAIN} -n {N_STEPS} --algo td2gn --env Pendulum-v1 --log-folder {tmp_path} "
        f"-conf {AQL_YAML} "
        f"-params n_envs:2 {SMALL} "
        "policy:\"'sb3_stabq.td2gn.policies.MlpPolicy'\""
    )
    return_code = call(cmd)
    _assert_eq(return_code, 0)


def test_python_config_file(tmp_path):
    # sb3_stabq: a python config of our own (the zoo's example is for PPO), as a file path
    config = tmp_path / "td2gn_config.py"
    entry = "dict(policy='MlpPolicy', n_timesteps=100, learning_starts=50)"
    config.write_text(f"hyperparams = {{'MountainCarContinuous-v0': {entry}}}\n")
    cmd = f"{TRAIN} -n {N_STEPS} --algo td2gn --env MountainCarContinuous-v0 --log-folder {tmp_path} -conf {config} "
    return_code = call(cmd)
    _assert_eq(return_code, 0)


def test_default_hyperparameters(tmp_path):
    # Test that 'default' hyperparameters are used when env-specific ones are missing.
    # Create a custom config file with a 'default' entry but no specific env entry.
    # sb3_stabq: td2gn on Pendulum-v1 / MountainCarContinuous-v0 (ppo on CartPole-v1 / Pendulum-v1)
    config_content = """
default:
  policy: 'MlpPolicy'
  n_timesteps: 200
  learning_starts: 50
"""
    config_path = tmp_path / "default_hyperparams.yml"
    config_path.write_text(config_content)

    cmd = f"{TRAIN} -n {N_STEPS} --algo td2gn --env Pendulum-v1 --log-folder {tmp_path} -conf {config_path} "
    return_code = call(cmd)
    _assert_eq(return_code, 0)

    missing_default_config_content = """
Pendulum-v1:
  policy: 'MlpPolicy'
  n_timesteps: 200
"""
    missing_default_config_path = tmp_path / "missing_default_hyperparams.yml"
    missing_default_config_path.write_text(missing_default_config_content)

    cmd = (
        f"{TRAIN} -n {N_STEPS} --algo td2gn --env MountainCarContinuous-v0 --log-folder {tmp_path} "
        f"-conf {missing_default_config_path} "
    )
    return_code = call(cmd)
    _assert_eq(return_code, 1)
