"""Navigation-ND (thesis 3.2): move toward the origin of R^n; the same problem at every dimension."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

#: the dimensions registered as ``Navigation{n}D-v0`` (thesis fig. 3.1 sweeps 2 to 50 and beyond)
NAVIGATION_DIMENSIONS = (1, 2, 5, 10, 20, 50, 100)
MAX_EPISODE_STEPS = 1000


class NavigationEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    Observation s in R^n, action a in [-1, 1]^n, ``s0 ~ N(0, I)``, ``s' = s + a``,
    reward ``(||s|| - ||s'||) / sqrt(n)``. Never terminates; registered with a 1000-step time limit.
    Randomness comes only from ``reset(seed=...)`` (the environment's own generator).

    :param n: dimension of the position and of the action
    """

    metadata = {"render_modes": []}  # noqa: RUF012  (gymnasium declares it an instance attribute)

    def __init__(self, n: int = 2) -> None:
        if n < 1:
            raise ValueError(f"Navigation needs a dimension n >= 1, got n={n}.")
        self.n = n
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        self._position = np.zeros(n, dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._position = self.np_random.standard_normal(self.n)
        return self._position.astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        next_position = self._position + action
        reward = (np.linalg.norm(self._position) - np.linalg.norm(next_position)) / np.sqrt(self.n)
        self._position = next_position
        return self._position.astype(np.float32), float(reward), False, False, {}


def register_navigation_envs() -> None:
    """Register ``Navigation{n}D-v0`` for every n of :data:`NAVIGATION_DIMENSIONS` (idempotent)."""
    for n in NAVIGATION_DIMENSIONS:
        env_id = f"Navigation{n}D-v0"
        if env_id not in gym.registry:
            gym.register(
                env_id,
                entry_point="sb3_stabq.envs.navigation:NavigationEnv",
                max_episode_steps=MAX_EPISODE_STEPS,
                kwargs={"n": n},
            )
