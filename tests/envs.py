"""Tiny environments for the tests."""

import gymnasium as gym
import numpy as np


class ReachTargetEnv(gym.Env):
    """Observation in R^3, action in [-1, 1]^action_dim, reward -||a - target(obs)||^2, 20-step episodes."""

    def __init__(self, action_dim: int = 2):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (action_dim,), np.float32)
        self._obs = np.zeros(3, np.float32)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        self._obs = self.np_random.uniform(-1, 1, 3).astype(np.float32)
        return self._obs, {}

    def step(self, action):
        target = 0.5 * self._obs[: self.action_space.shape[0]]
        reward = -float(np.sum((np.asarray(action) - target) ** 2))
        self._t += 1
        self._obs = self.np_random.uniform(-1, 1, 3).astype(np.float32)
        return self._obs, reward, False, self._t >= 20, {}


class NaNRewardAfter(gym.Wrapper):
    """``env`` whose rewards are NaN after ``after`` steps (for the non-finite-loss guard)."""

    def __init__(self, env, after):
        super().__init__(env)
        self.after, self.steps = after, 0

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        return obs, (float("nan") if self.steps > self.after else reward), terminated, truncated, info
