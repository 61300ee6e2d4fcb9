# Adapted from rl_zoo3 2.9.2, tests/test_callbacks.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-rl-baselines3-zoo in this folder.
# Changes: td2gn stands in for PPO, plus VecNormalize (`normalize`); every change is commented with "sb3_stabq:".
import pytest
import stable_baselines3 as sb3
from rl_zoo3.utils import get_callback_list

from .common import SMALL, TRAIN, _assert_eq, call

# sb3_stabq: the RL Zoo's own tests, end-to-end zoo runs (in this process; see common.py): the integration tier
pytestmark = pytest.mark.integration


def test_raw_stat_callback(tmp_path):
    # sb3_stabq: ppo on CartPole-v1 -> td2gn on Pendulum-v1
    cmd = (
        f"{TRAIN} -n 200 --algo td2gn --env Pendulum-v1 --log-folder {tmp_path} "
        f"--tensorboard-log {tmp_path} -params {SMALL} callback:\"'rl_zoo3.callbacks.RawStatisticsCallback'\""
    )
    return_code = call(cmd)
    _assert_eq(return_code, 0)


# sb3_stabq: VecNormalize through the zoo (normalize: true), which the zoo tests with PPO's YAML entries
def test_vec_normalize(tmp_path):
    cmd = f"{TRAIN} -n 200 --algo td2gn --env Pendulum-v1 --log-folder {tmp_path} -params {SMALL} normalize:True"
    _assert_eq(call(cmd), 0)
    assert (tmp_path / "td2gn" / "Pendulum-v1_1" / "Pendulum-v1" / "vecnormalize.pkl").is_file()


@pytest.mark.parametrize(
    "callback",
    [
        None,
        "rl_zoo3.callbacks.RawStatisticsCallback",
        [
            {"stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes": dict(max_episodes=3)},
            "rl_zoo3.callbacks.RawStatisticsCallback",
        ],
        [sb3.common.callbacks.StopTrainingOnMaxEpisodes(3)],
    ],
)
def test_get_callback(callback):
    hyperparams = {"callback": callback}
    callback_list = get_callback_list(hyperparams)
    if callback is None:
        assert len(callback_list) == 0
    elif isinstance(callback, str):
        assert len(callback_list) == 1
    else:
        assert len(callback_list) == len(callback)
