"""DeepMind Control through shimmy (``dm_control/<domain>-<task>-v0``), ready for ``MlpPolicy``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.spaces.utils import flatten, flatten_space


class FlattenFloat32Observation(gym.ObservationWrapper[np.ndarray, np.ndarray, np.ndarray]):
    """
    Flatten a Dict observation (DMC's position, velocity, ...) into one float32 vector, for ``MlpPolicy``.
    ``MultiInputPolicy`` takes the Dict as it is; leave this wrapper out then. Usable from RL Zoo YAML as
    ``env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation``.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = flatten_space(env.observation_space)
        assert isinstance(space, gym.spaces.Box)
        self.observation_space = gym.spaces.Box(space.low.astype(np.float32), space.high.astype(np.float32), dtype=np.float32)

    def observation(self, observation: object) -> np.ndarray:
        return np.asarray(flatten(self.env.observation_space, observation), dtype=np.float32)
