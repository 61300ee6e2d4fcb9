"""Float64 observations are stored as float32 in the replay buffer (sb3_stabq.infra.buffers): half the memory and half
the checkpoint, and the same training to the bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_stabq import AQL, TD2GN, SACLite


class Float64Pendulum(gym.ObservationWrapper):
    """Pendulum-v1 with float64 observations that float32 cannot hold exactly (a third of Pendulum's), as MuJoCo's."""

    def __init__(self) -> None:
        super().__init__(gym.make("Pendulum-v1"))
        space = self.env.observation_space
        self.observation_space = gym.spaces.Box(space.low / 3.0, space.high / 3.0, dtype=np.float64)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return observation.astype(np.float64) / 3.0


class SB3ReplayBuffer(ReplayBuffer):
    """SB3's buffer under another name, which ``store_observations_as_float32`` leaves as SB3 made it (float64)."""


def _trained(algo: type, replay_buffer_class: type | None, env: gym.Env | DummyVecEnv | None = None) -> TD2GN:
    extra = {"asymmetry": 0.6} if algo is AQL else {}
    model = algo(
        "MlpPolicy", env or Float64Pendulum(), learning_starts=50, buffer_size=400, batch_size=32, seed=0,
        replay_buffer_class=replay_buffer_class, policy_kwargs={"net_arch": [32, 32]}, **extra,
    )  # fmt: skip
    model.learn(150)
    return model


@pytest.mark.parametrize("algo", [TD2GN, AQL, SACLite])
def test_float64_observations_are_stored_as_float32_and_train_bitwise_the_same(algo: type) -> None:
    ours, sb3 = _trained(algo, None), _trained(algo, SB3ReplayBuffer)
    buffer, sb3_buffer = ours.replay_buffer, sb3.replay_buffer
    assert buffer.observations.dtype == buffer.next_observations.dtype == np.float32
    assert sb3_buffer.observations.dtype == np.float64
    assert buffer.observations.nbytes * 2 == sb3_buffer.observations.nbytes
    np.testing.assert_array_equal(buffer.observations[:150], sb3_buffer.observations[:150].astype(np.float32))
    assert not np.array_equal(buffer.observations[:150], sb3_buffer.observations[:150])  # float32 did round them
    theirs = sb3.policy.state_dict()
    for name, tensor in ours.policy.state_dict().items():
        assert th.equal(tensor, theirs[name]), name


def test_a_vecnormalize_buffer_keeps_float64_observations() -> None:
    """VecNormalize normalizes the stored raw rows in float64 when it samples them: rounding them first would change the
    batches, so such a buffer stays as SB3 makes it."""
    model = _trained(TD2GN, None, VecNormalize(DummyVecEnv([Float64Pendulum])))
    assert model.replay_buffer.observations.dtype == np.float64
