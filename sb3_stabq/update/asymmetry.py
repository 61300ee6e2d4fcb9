"""``asymmetry="auto"``: alpha of the asymmetric critic loss adjusted during training, the future work the thesis
proposes (sections 3.6 and 4), in the way SAC's ``ent_coef="auto"`` adjusts the entropy coefficient.

The rule is a calibration against Monte-Carlo returns, after ACC (Dorka et al. 2022, "Adaptively Calibrated Critic
Estimates for Deep Reinforcement Learning"). Every :data:`UPDATE_EVERY` environment steps:

1. :func:`monte_carlo_returns` computes the discounted return ``G_t`` observed from each step of the finished
   episodes among the replay buffer's newest :data:`WINDOW` rows (each environment's column separately). A step
   counts if its episode terminated, or if it has at least ``horizon`` steps left before a time-limit truncation,
   whose tail is bootstrapped with the target critic: ``G_t = sum_k gamma^k r_{t+k} + gamma^(T-t) Q(s_T, pi(s_T))``,
   a tail weighted by ``gamma^horizon <= 0.05`` (an episode shorter than ``2 * horizon`` counts its first half).
2. :func:`relative_q_bias` compares them with the critic at those steps, the ensemble minimum (as in the TD target):
   ``b = mean(Q(s_t, a_t) - G_t) / mean|G_t|``.
3. :func:`asymmetry_step` moves alpha in logit space, leaking back towards the initial alpha ``alpha_0``:
   ``logit(alpha) = logit(alpha_0) + (1 - LEAK) * (logit(alpha) - logit(alpha_0)) + LEARNING_RATE * clip(b, -1, 1)``.
   An over-estimating critic (b > 0) raises alpha, which penalizes positive TD errors more (thesis 3.4); an
   under-estimating one lowers it. A bias that persists holds alpha at most ``LEARNING_RATE / LEAK`` (one unit)
   from ``logit(alpha_0)``: 0.27 to 0.73 from 0.5; when it goes away, so does the excursion, by a factor ``1 - LEAK``
   per adjustment. Alpha stays in ``[ALPHA_MIN, ALPHA_MAX]``.

The leak is the second version of the rule (issue 36). The first integrated the bias without it:
``benchmarks/results/auto_asymmetry_diagnosis/`` measured, on BipedalWalker-v3, a bias near 1 (the critic's
``Q ~ 0`` against returns that its falls dominate) for 30 adjustments, which drove alpha to 0.95, and 29 maximal
steps back. The same measurement ruled out two other causes: b on noise-free rollouts of the actor was as high, and
b without the warm-up's random rows was within 0.05 of b with them.

The returns are those of the behaviour policy, exploration noise included, while Q values the noiseless policy
after the first action: the rule leans towards pessimism by what the noise costs.
``benchmarks/measure/auto_asymmetry_rules.py`` compares this rule with a bandit over fixed alphas rewarded by the
change in episode return (after TOP, Moskovitz et al. 2021).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize

UPDATE_EVERY = 1000  # environment steps between two adjustments
WARMUP_STEPS = 2000  # the first adjustment comes this many steps after learning_starts (the critic has learned a bit)
WINDOW = 5000  # newest replay-buffer rows (per environment) the returns are computed from
MAX_POINTS = 1024  # steps evaluated by the critic per adjustment (evenly spaced over the eligible ones)
LEARNING_RATE = 0.1  # logit(alpha) moves by at most this much per adjustment, before the leak
LEAK = 0.1  # the fraction of alpha's excursion from its initial value (in logit space) forgotten per adjustment
TAIL_WEIGHT = 0.05  # a truncated episode's steps count if gamma^(steps left) <= this
ALPHA_MIN, ALPHA_MAX = 0.02, 0.98


def parse_asymmetry(value: float | str) -> tuple[float, bool]:
    """``0.6`` -> ``(0.6, False)``; ``"auto"`` -> ``(0.5, True)``; ``"auto_0.7"`` -> ``(0.7, True)``."""
    if isinstance(value, str):
        match = re.fullmatch(r"auto(?:_(\d*\.?\d+(?:e-?\d+)?))?", value)
        if match is None:
            raise ValueError(
                f"asymmetry={value!r}: use a number in (0, 1), 'auto' (adjusted during training from 0.5) or "
                "'auto_0.6' (adjusted from 0.6)."
            )
        initial = 0.5 if match.group(1) is None else float(match.group(1))
        if not ALPHA_MIN <= initial <= ALPHA_MAX:
            raise ValueError(
                f"asymmetry={value!r}: the initial alpha of 'auto_<alpha>' must lie in [{ALPHA_MIN}, {ALPHA_MAX}], "
                "e.g. 'auto_0.6'."
            )
        return initial, True
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value < 1.0:
        raise ValueError(
            f"asymmetry={value!r} is outside (0, 1): use 0.5 for the ordinary squared error, more (e.g. 0.6) to "
            "penalize over-estimation more, less to penalize under-estimation more, or 'auto' to adjust it."
        )
    return float(value), False


def tail_horizon(gamma: float) -> int:
    """The fewest steps ``h`` with ``gamma^h <= TAIL_WEIGHT`` (299 for gamma 0.99), at most half the window."""
    if gamma <= TAIL_WEIGHT:
        return 1
    return min(math.ceil(math.log(TAIL_WEIGHT) / math.log(gamma)), WINDOW // 2)


def monte_carlo_returns(
    rewards: np.ndarray,
    dones: np.ndarray,
    timeouts: np.ndarray,
    tail_values: np.ndarray,
    gamma: float,
    horizon: int,
) -> tuple[np.ndarray, np.ndarray]:
    """
    Discounted returns of consecutive steps, per environment column (step 1 of the rule above).

    :param rewards: ``(T, n_envs)`` rewards in time order
    :param dones: ``(T, n_envs)`` 1 where an episode ended (terminated or truncated)
    :param timeouts: ``(T, n_envs)`` 1 where it was truncated by a time limit
    :param tail_values: ``(T, n_envs)`` the value of the next state, used where ``timeouts`` is 1
    :param horizon: the steps a truncated episode must have left after a step for that step to count; an episode
        shorter than twice that counts its first half (the tail's weight ``gamma^(steps left)`` is then larger, and
        a critic's bias shows damped in ``Q - G`` but with its sign)
    :return: ``G`` ``(T, n_envs)`` and ``eligible`` ``(T, n_envs)``: whether ``G`` is the step's return (its episode
        ended within the rows: terminated, or truncated with enough steps left)
    """
    n_steps, n_envs = rewards.shape
    since = np.zeros((n_steps, n_envs), dtype=np.int64)  # steps since the episode began (a lower bound at row 0)
    for t in range(1, n_steps):
        since[t] = np.where(dones[t - 1].astype(bool), 0, since[t - 1] + 1)
    returns = np.zeros((n_steps, n_envs), dtype=np.float64)
    eligible = np.zeros((n_steps, n_envs), dtype=bool)
    running = np.zeros(n_envs)
    known = np.zeros(n_envs, dtype=bool)  # an episode end lies ahead within the rows
    exact = np.zeros(n_envs, dtype=bool)  # ... and it was a termination (no bootstrapped tail)
    left = np.zeros(n_envs, dtype=np.int64)  # steps to that end, this one included
    for t in range(n_steps - 1, -1, -1):
        ended, truncated = dones[t].astype(bool), timeouts[t].astype(bool)
        tail = np.where(truncated, tail_values[t], 0.0)
        running = rewards[t] + gamma * np.where(ended, tail, running)
        known |= ended
        exact = np.where(ended, ~truncated, exact)
        left = np.where(ended, 1, left + 1)
        returns[t] = running
        needed = np.minimum(horizon, (since[t] + left + 1) // 2)
        eligible[t] = known & (exact | (left >= needed))
    return returns, eligible


def relative_q_bias(q_values: th.Tensor, returns: th.Tensor) -> float:
    """``mean(Q - G) / mean|G|`` (step 2): positive where the critic over-estimates the observed returns."""
    return float((q_values - returns).mean() / returns.abs().mean().clamp_min(1e-6))


def _logit(alpha: float) -> float:
    return math.log(alpha / (1.0 - alpha))


def asymmetry_step(alpha: float, bias: float, initial: float = 0.5, leak: float = LEAK) -> float:
    """Step 3: ``logit(alpha) = logit(initial) + (1 - leak) * (logit(alpha) - logit(initial)) + LEARNING_RATE *
    clip(bias, -1, 1)``, kept in ``[ALPHA_MIN, ALPHA_MAX]`` (``leak=0``: the rule's first version)."""
    excursion = (1.0 - leak) * (_logit(alpha) - _logit(initial)) + LEARNING_RATE * max(-1.0, min(1.0, bias))
    return min(ALPHA_MAX, max(ALPHA_MIN, 1.0 / (1.0 + math.exp(-(_logit(initial) + excursion)))))


def _take(array: np.ndarray | dict[str, np.ndarray], rows: np.ndarray, envs: np.ndarray) -> Any:
    """``array[rows, envs]`` of a buffer's storage, for each key of a Dict observation."""
    if isinstance(array, dict):
        return {key: value[rows, envs] for key, value in array.items()}
    return array[rows, envs]


@dataclasses.dataclass(frozen=True)
class AsymmetryCalibrator:
    """
    The rule above as one object, which the algorithm calls at each adjustment: :meth:`points` reads the replay
    buffer (its public arrays only), the algorithm evaluates its critic there, and :meth:`next_alpha` turns the
    critic's values into alpha's next value.

    :param gamma: the algorithm's discount
    :param initial: the initial alpha, which the excursions leak back to
    :param since_step: leave out the rows of the steps before this one (``learning_starts``: the warm-up's random
        actions)
    :param leak: of alpha's excursion per adjustment (0: the rule's first version)
    """

    gamma: float
    initial: float = 0.5
    since_step: int = 0
    leak: float = LEAK

    def points(
        self,
        buffer: ReplayBuffer,
        bootstrap: Callable[[Any], np.ndarray],
        vec_normalize_env: VecNormalize | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray] | None:
        """
        Observations, actions and observed discounted returns of up to :data:`MAX_POINTS` steps of the finished
        episodes among the newest :data:`WINDOW` rows (steps 1 of the rule), ``None`` if there are none yet.

        :param bootstrap: the value of a batch of (normalized) next observations at a time-limit truncation,
            ``min_i Q_target(s_T, pi(s_T))``
        :param vec_normalize_env: the ``VecNormalize`` wrapper whose statistics normalize observations and rewards
        """
        normalize_obs = (lambda obs: obs) if vec_normalize_env is None else vec_normalize_env.normalize_obs
        normalize_reward = (
            (lambda reward: reward)
            if vec_normalize_env is None
            else (lambda reward: vec_normalize_env.normalize_reward(reward).astype(np.float32))
        )
        filled = buffer.buffer_size if buffer.full else buffer.pos
        first_row = 0 if buffer.full else -(-self.since_step // buffer.n_envs)
        count = min(filled - first_row, WINDOW)
        if count <= 0:
            return None
        rows = (buffer.pos - count + np.arange(count)) % buffer.buffer_size
        dones, timeouts = buffer.dones[rows], buffer.timeouts[rows] * buffer.dones[rows]
        tail_values = np.zeros(dones.shape)
        truncated = np.nonzero(timeouts)
        if len(truncated[0]):  # bootstrap a time limit's tail
            next_rows = rows[truncated[0]]
            if buffer.optimize_memory_usage:
                next_observations = _take(buffer.observations, (next_rows + 1) % buffer.buffer_size, truncated[1])
            else:
                next_observations = _take(buffer.next_observations, next_rows, truncated[1])
            tail_values[truncated] = bootstrap(normalize_obs(next_observations))
        rewards = normalize_reward(buffer.rewards[rows])
        returns, eligible = monte_carlo_returns(rewards, dones, timeouts, tail_values, self.gamma, tail_horizon(self.gamma))
        steps, envs = np.nonzero(eligible)
        if len(steps) == 0:
            return None
        pick = np.linspace(0, len(steps) - 1, min(MAX_POINTS, len(steps))).round().astype(int)
        steps, envs = steps[pick], envs[pick]
        observations = normalize_obs(_take(buffer.observations, rows[steps], envs))
        return observations, buffer.actions[rows[steps], envs], returns[steps, envs]

    def next_alpha(self, alpha: float, q_values: th.Tensor, returns: th.Tensor) -> tuple[float, float]:
        """Steps 2 and 3: alpha's next value from the critic's values at the points, and the relative bias ``b``."""
        bias = relative_q_bias(q_values, returns)
        return asymmetry_step(alpha, bias, self.initial, self.leak), bias
