"""Training diagnostics as SB3 callbacks, usable from the RL Zoo's YAML (``callback:`` entries)."""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from rl_zoo3.utils import get_wrapper_class
from stable_baselines3.common.callbacks import BaseCallback


def discounted_return(rewards: np.ndarray, gamma: float) -> float:
    """Monte-Carlo return of one episode from its first step: ``sum_t gamma^t r_t``."""
    return float(np.sum(rewards * gamma ** np.arange(len(rewards))))


class QOverestimationCallback(BaseCallback):
    """
    Every ``eval_freq`` steps, run ``n_eval_episodes`` deterministic episodes on a separate environment and log
    the critic's over-estimation at the start of each: ``Q(s0, a0) - sum_t gamma^t r_t`` (thesis fig. 3.2), where
    ``a0`` is the deterministic action and Q is the mean over the critic ensemble (both twins for TD3/SAC).

    Logged as ``eval/q_start``, ``eval/mc_return`` and ``eval/q_overestimation``; with ``log_path`` the values are
    also written to ``log_path/q_overestimation.npz`` (arrays ``timesteps``, ``q_start`` and ``mc_return``, one row
    per evaluation, one column per episode). From the RL Zoo's YAML::

        callback:
          - sb3_stabq.infra.callbacks.QOverestimationCallback:
              eval_freq: 10000

    :param eval_freq: evaluate every this many calls (environment steps with one environment)
    :param n_eval_episodes: episodes per evaluation (their starting states differ)
    :param env_id: the evaluation environment; by default the training environment's Gymnasium id
    :param env_kwargs: keyword arguments for ``gym.make``
    :param env_wrapper: wrappers applied to the evaluation environment, in the zoo's ``env_wrapper`` format
    :param log_path: folder for ``q_overestimation.npz``; ``None`` only logs
    :param seed: seed of the first evaluation episode (each later episode uses the next seed)
    """

    def __init__(
        self,
        eval_freq: int = 10_000,
        n_eval_episodes: int = 1,
        env_id: str | None = None,
        env_kwargs: dict[str, Any] | None = None,
        env_wrapper: str | list | dict | None = None,
        log_path: str | None = None,
        seed: int = 0,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if eval_freq < 1 or n_eval_episodes < 1:
            raise ValueError(f"eval_freq and n_eval_episodes must be >= 1, got {eval_freq} and {n_eval_episodes}")
        self.eval_freq = eval_freq
        self.n_eval_episodes = n_eval_episodes
        self.env_id = env_id
        self.env_kwargs = env_kwargs or {}
        self.env_wrapper = env_wrapper
        self.log_path = log_path
        self.seed = seed
        self.eval_env: gym.Env | None = None
        self.timesteps: list[int] = []
        self.q_start: list[list[float]] = []
        self.mc_return: list[list[float]] = []

    def _init_callback(self) -> None:
        env_id = self.env_id or self.training_env.get_attr("spec")[0].id
        env = gym.make(env_id, **self.env_kwargs)
        wrapper = get_wrapper_class({"env_wrapper": self.env_wrapper}) if self.env_wrapper else None
        self.eval_env = wrapper(env) if wrapper is not None else env

    def _on_step(self) -> bool:
        if self.n_calls % self.eval_freq == 0:
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if self.eval_env is not None:
            self.eval_env.close()

    def evaluate(self) -> None:
        """Run the episodes, log their mean values and append them to ``q_overestimation.npz``."""
        q_values, returns = [], []
        for episode in range(self.n_eval_episodes):
            q_value, episode_return = self._episode(self.seed + episode)
            q_values.append(q_value)
            returns.append(episode_return)
        self.timesteps.append(self.num_timesteps)
        self.q_start.append(q_values)
        self.mc_return.append(returns)
        self.logger.record("eval/q_start", float(np.mean(q_values)))
        self.logger.record("eval/mc_return", float(np.mean(returns)))
        self.logger.record("eval/q_overestimation", float(np.mean(q_values) - np.mean(returns)))
        self._write()

    def _write(self) -> None:
        if self.log_path is not None:
            os.makedirs(self.log_path, exist_ok=True)
            np.savez(
                os.path.join(self.log_path, "q_overestimation.npz"),
                timesteps=np.array(self.timesteps),
                q_start=np.array(self.q_start),
                mc_return=np.array(self.mc_return),
            )

    def state_dict(self) -> dict[str, Any]:
        """The evaluations so far (kept in a checkpoint by ``ResumableTraining``)."""
        return {"timesteps": self.timesteps, "q_start": self.q_start, "mc_return": self.mc_return}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from ``state_dict()``'s evaluations, and rewrite ``q_overestimation.npz`` with them."""
        self.timesteps, self.q_start, self.mc_return = (list(state[key]) for key in ("timesteps", "q_start", "mc_return"))
        if self.timesteps:
            self._write()

    def _episode(self, seed: int) -> tuple[float, float]:
        """Q(s0, a0) of the deterministic policy, and the discounted return it then collects."""
        assert self.eval_env is not None
        obs, _ = self.eval_env.reset(seed=seed)
        q_value = self.q_value(obs)
        rewards, done = [], False
        while not done:
            action, _ = self.model.predict(self._normalize(obs), deterministic=True)
            obs, reward, terminated, truncated, _ = self.eval_env.step(action)
            rewards.append(float(reward))
            done = terminated or truncated
        return q_value, discounted_return(np.array(rewards), self.model.gamma)  # type: ignore[attr-defined]

    def q_value(self, obs: Any) -> float:
        """Mean of the critic ensemble at ``(obs, deterministic action)``; the critic sees actions in [-1, 1]."""
        policy = self.model.policy
        obs = self._normalize(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        scaled_action = policy.scale_action(action)  # type: ignore[operator]
        obs_tensor, _ = policy.obs_to_tensor(obs)
        with th.no_grad():
            q = policy.critic(obs_tensor, th.as_tensor(scaled_action, device=policy.device).reshape(1, -1))  # type: ignore[operator]
        if isinstance(q, (tuple, list)):  # SB3's ContinuousCritic: one (batch, 1) tensor per critic
            q = th.stack(q)
        return float(q.mean())

    def _normalize(self, obs: Any) -> Any:
        vec_normalize = self.model.get_vec_normalize_env()
        return obs if vec_normalize is None else vec_normalize.normalize_obs(obs)
