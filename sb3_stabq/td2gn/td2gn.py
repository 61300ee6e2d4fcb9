"""TD2GN: DDPG with twin critics and GroupNorm critics (thesis chapter 3)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, GymEnv, ReplayBufferSamples, Schedule

from sb3_stabq.td2gn.policies import CnnPolicy, DeterministicActor, MlpPolicy, MultiInputPolicy, TD2GNPolicy
from sb3_stabq.update.compile import CompileUpdate
from sb3_stabq.update.losses import actor_q_loss
from sb3_stabq.update.off_policy import EnsembleCriticAlgorithm, NonFinitePolicy, ThesisConfiguration
from sb3_stabq.update.precision import Precision


def clipped_noise_action(mu: th.Tensor, noise_std: float, noise_clip: float) -> th.Tensor:
    """
    ``clip(mu + clip(N(0, noise_std^2), -noise_clip, noise_clip), -1, 1)``: a sample of the deterministic
    policy's truncated Gaussian (thesis 2.1.2), used for the TD target (TD3's target policy smoothing) and
    for the actor loss. ``noise_std=0`` returns ``mu``.
    """
    if noise_std == 0.0:
        return mu
    noise = (th.randn_like(mu) * noise_std).clamp_(-noise_clip, noise_clip)
    return (mu + noise).clamp_(-1.0, 1.0)


class TD2GN(EnsembleCriticAlgorithm):
    """
    TD2GN: DDPG with twin critics (the TD target is the minimum over ``n_critics`` critics), normalized
    critics (``Linear -> GroupNorm(16) -> ReLU``), an actor update every gradient step, and optionally the
    alpha-asymmetric critic loss. Thesis *Stabilizing Q-Learning for Continuous Control*, chapter 3.

    The TD target uses the online actor: ``a' = clip(mu(s') + clip(N(0, 0.2^2), -0.3, 0.3), -1, 1)``, and
    the EMA target critic (``tau < 1``) or the online critic under ``no_grad`` (``tau = 1``, no copy kept).
    The actor minimizes ``-mean_{i, batch} Q_i(s, a)`` with ``a`` drawn the same way from ``mu(s)``.

    :param policy: ``"MlpPolicy"``, ``"CnnPolicy"`` (images), ``"MultiInputPolicy"`` (Dict) or a :class:`TD2GNPolicy`
        subclass
    :param env: the environment (a Gymnasium env, a VecEnv or a registered id)
    :param learning_rate: Adam learning rate of actor and critic (a float or a schedule); 1e-3 by default, the
        thesis' 3e-4 in :class:`TD2GNThesis`
    :param buffer_size: replay buffer size
    :param learning_starts: steps of uniform random actions before learning starts
    :param batch_size: minibatch size of each gradient step
    :param tau: EMA rate of the target critic (0.02 by default, the thesis' 0.005 in :class:`TD2GNThesis`); ``1.0``
        means no target network, ``0`` a frozen one
    :param gamma: discount factor
    :param train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``)
    :param gradient_steps: gradient steps after each rollout (``-1``: as many as environment steps)
    :param action_noise: exploration noise; ``None`` uses Gaussian noise of std ``exploration_noise``
    :param exploration_noise: std of the Gaussian exploration noise when ``action_noise`` is ``None``
        (0 for none)
    :param replay_buffer_class: replay buffer class, e.g. ``HerReplayBuffer``
    :param replay_buffer_kwargs: its keyword arguments
    :param optimize_memory_usage: SB3's memory-efficient replay buffer
    :param n_steps: n-step returns
    :param target_policy_noise: std of the noise on the target action
    :param target_noise_clip: clip of the target and actor-update noise
    :param actor_noise: std of the noise on the action of the actor loss (0: plain deterministic policy gradient)
    :param asymmetry: alpha of the asymmetric critic loss in (0, 1); 0.5 is the squared error. ``"auto"`` adjusts it
        during training from 0.5 (``"auto_0.6"``: from 0.6) by the critic's bias against the returns observed in the
        replay buffer (``sb3_stabq.update.asymmetry``), logged as ``train/asymmetry`` and ``train/q_bias``
    :param on_non_finite: ``"raise"`` or ``"skip"`` an update whose loss is NaN/inf
    :param compile_update: ``"auto"`` compiles the update (``torch.compile``; CUDA graphs on a GPU) for a
        ``learn()`` call of at least 20k training steps, ``True``/``False`` always/never, ``"cuda-graphs"`` on CUDA
    :param precision: ``"fp32"`` (default), ``"bf16"`` (the update's matrix products in bfloat16, weights and
        Adam's state in float32) or ``"auto"`` (bf16 where the hardware has it; ``sb3_stabq.update.precision``)
    :param stats_window_size: episodes averaged for rollout logging
    :param tensorboard_log: tensorboard log folder
    :param policy_kwargs: keyword arguments of the policy (``net_arch``, ``n_critics``, ``critic_norm``,
        ``norm_groups``, ``actor_norm``, ``critic_arch``, ``n_blocks``, ...). ``actor_norm`` is ``"group"`` unless
        given (GroupNorm after each hidden layer of the actor too; ``None`` in :class:`TD2GNThesis`)
    :param verbose: 0 none, 1 info, 2 debug
    :param seed: random seed
    :param device: ``"cpu"``, ``"cuda"`` or ``"auto"``
    :param _init_setup_model: whether to build the networks now
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "CnnPolicy": CnnPolicy,
        "MultiInputPolicy": MultiInputPolicy,
    }
    policy: TD2GNPolicy
    actor: DeterministicActor
    # The levers benchmarks/results/recipe_1e5 kept (with learning_rate=1e-3 and tau=0.02): docs/modules/td2gn.md,
    # "Defaults".
    default_policy_kwargs: ClassVar[dict[str, Any]] = {"actor_norm": "group"}

    def __init__(
        self,
        policy: str | type[TD2GNPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 10_000,
        batch_size: int = 256,
        tau: float = 0.02,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        exploration_noise: float = 0.2,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.3,
        actor_noise: float = 0.2,
        asymmetry: float | str = 0.5,
        on_non_finite: NonFinitePolicy = "raise",
        compile_update: CompileUpdate = "auto",
        precision: Precision = "fp32",
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            asymmetry=asymmetry,
            on_non_finite=on_non_finite,
            compile_update=compile_update,
            precision=precision,
        )
        self.exploration_noise = exploration_noise
        self.target_policy_noise = target_policy_noise
        self.target_noise_clip = target_noise_clip
        self.actor_noise = actor_noise
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.action_noise is None and self.exploration_noise > 0:
            action_dim = self.action_space.shape[0]  # type: ignore[index]
            self.action_noise = NormalActionNoise(np.zeros(action_dim), self.exploration_noise * np.ones(action_dim))

    def _gradient_step(self, data: ReplayBufferSamples | DictReplayBufferSamples, lr: th.Tensor) -> dict[str, th.Tensor]:
        with th.no_grad():
            next_actions = clipped_noise_action(
                self.actor(data.next_observations), self.target_policy_noise, self.target_noise_clip
            )
        critic_loss, q_mean = self._critic_step(data, next_actions, lr)

        actions = clipped_noise_action(self.actor(data.observations), self.actor_noise, self.target_noise_clip)
        actor_loss = actor_q_loss(self.critic(data.observations, actions))
        actor_loss = self._optimizer_step(self.actor.optimizer, actor_loss, lr)
        self._update_target()
        return {"critic_loss": critic_loss, "actor_loss": actor_loss, "q_mean": q_mean}


class TD2GNThesis(ThesisConfiguration, TD2GN):
    """
    TD2GN with the thesis' configuration (section 3.2), which was TD2GN's default until the recipe_1e5 screen:
    learning rate 3e-4, tau 0.005 and an actor without normalization (``actor_norm=None``), where :class:`TD2GN`
    has 1e-3, 0.02 and a GroupNorm actor. Otherwise the same algorithm and model: a file saved by either loads into
    both. The arguments are :class:`TD2GN`'s. In the RL Zoo: ``--algo td2gn_thesis``.
    """
