"""SACLite: SAC without the entropy term in the TD target, on normalized twin critics (thesis chapter 2)."""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, GymEnv, ReplayBufferSamples, Schedule

from sb3_stabq.saclite.policies import (
    CNFPolicy,
    CnnCNFPolicy,
    CnnPolicy,
    CnnVQLPolicy,
    MlpPolicy,
    MultiInputCNFPolicy,
    MultiInputPolicy,
    MultiInputVQLPolicy,
    SACLitePolicy,
    StochasticActor,
    VQLActor,
    VQLPolicy,
)
from sb3_stabq.update.compile import CompileUpdate
from sb3_stabq.update.losses import entropy_coef_loss, max_entropy_actor_loss
from sb3_stabq.update.off_policy import EnsembleCriticAlgorithm, NonFinitePolicy, ThesisConfiguration
from sb3_stabq.update.precision import Precision


class SACLite(EnsembleCriticAlgorithm):
    """
    SACLite (thesis chapter 2): twin normalized critics trained toward ``r + gamma * min_i Q_i(s', a')`` with
    ``a' ~ pi(.|s')`` and **no entropy term in the target**; the actor maximizes
    ``E_{a ~ pi(.|s)}[mean_i Q_i(s, a) - beta * log pi(a|s)]``.

    :param policy: ``"MlpPolicy"`` (squashed Gaussian), ``"CNFPolicy"`` (normalizing flow), ``"VQLPolicy"``
        (variational), their ``Cnn`` (images) and ``MultiInput`` (Dict) variants (``"CnnPolicy"``,
        ``"CnnCNFPolicy"``, ``"MultiInputPolicy"``, ...), or a :class:`SACLitePolicy` subclass
    :param env: the environment
    :param learning_rate: Adam learning rate of actor, critic and entropy coefficient; 1e-3 by default, the thesis'
        3e-4 in :class:`SACLiteThesis`
    :param buffer_size: replay buffer size
    :param learning_starts: steps of uniform random actions before learning starts
    :param batch_size: minibatch size
    :param tau: EMA rate of the target critic (0.02 by default, the thesis' 0.005 in :class:`SACLiteThesis`);
        ``1.0`` means no target network, ``0`` a frozen one
    :param gamma: discount factor
    :param train_freq: update the model every ``train_freq`` steps
    :param gradient_steps: gradient steps after each rollout
    :param action_noise: optional extra exploration noise (as in SB3's SAC)
    :param replay_buffer_class: replay buffer class, e.g. ``HerReplayBuffer``
    :param replay_buffer_kwargs: its keyword arguments
    :param optimize_memory_usage: SB3's memory-efficient replay buffer
    :param n_steps: n-step returns
    :param ent_coef: beta: ``"auto"`` (automatic tuning, initial value 1), ``"auto_0.1"`` (initial value 0.1),
        or a fixed float (the thesis uses 1e-7 on DMC)
    :param target_entropy: target of the automatic tuning; ``"auto"`` is ``-dim(A)``
    :param inference_coef: weight of the maximum-likelihood loss of VQL's inference network q(z|a,s)
    :param asymmetry: alpha of the asymmetric critic loss in (0, 1); 0.5 is the squared error (``"auto"`` is for
        TD2GN and AQL: it calibrates Q against observed returns, which hold no entropy bonus)
    :param on_non_finite: ``"raise"`` or ``"skip"`` an update whose loss is NaN/inf
    :param compile_update: ``"auto"`` compiles the update (``torch.compile``; CUDA graphs on a GPU) for a
        ``learn()`` call of at least 20k training steps, ``True``/``False`` always/never, ``"cuda-graphs"`` on CUDA
    :param precision: ``"fp32"`` (default), ``"bf16"`` (the update's matrix products in bfloat16, weights and
        Adam's state in float32) or ``"auto"`` (bf16 where the hardware has it; ``sb3_stabq.update.precision``)
    :param stats_window_size: episodes averaged for rollout logging
    :param tensorboard_log: tensorboard log folder
    :param policy_kwargs: keyword arguments of the policy (``net_arch``, ``n_critics``, ``critic_norm``,
        ``actor_norm``, ``actor_kwargs=dict(n_flow_layers=...)`` or ``dict(latent_dim=...)``, ...). ``actor_norm`` is
        ``"group"`` unless given (GroupNorm after each hidden layer of the actor too; ``None`` in
        :class:`SACLiteThesis`)
    :param verbose: 0 none, 1 info, 2 debug
    :param seed: random seed
    :param device: ``"cpu"``, ``"cuda"`` or ``"auto"``
    :param _init_setup_model: whether to build the networks now
    """

    _supports_auto_asymmetry = False  # its soft Q includes the entropy bonus, which observed returns do not
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "CNFPolicy": CNFPolicy,
        "VQLPolicy": VQLPolicy,
        "CnnPolicy": CnnPolicy,
        "CnnCNFPolicy": CnnCNFPolicy,
        "CnnVQLPolicy": CnnVQLPolicy,
        "MultiInputPolicy": MultiInputPolicy,
        "MultiInputCNFPolicy": MultiInputCNFPolicy,
        "MultiInputVQLPolicy": MultiInputVQLPolicy,
    }
    policy: SACLitePolicy
    actor: StochasticActor
    # The levers benchmarks/results/saclite_recipe_1e5 kept (with learning_rate=1e-3 and tau=0.02), TD2GN's:
    # docs/modules/saclite.md, "Defaults".
    default_policy_kwargs: ClassVar[dict[str, Any]] = {"actor_norm": "group"}

    def __init__(
        self,
        policy: str | type[SACLitePolicy],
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
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        ent_coef: str | float = "auto",
        target_entropy: str | float = "auto",
        inference_coef: float = 1.0,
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
        self.ent_coef = ent_coef
        self.target_entropy = target_entropy
        self.inference_coef = inference_coef
        self.log_ent_coef: th.Tensor | None = None
        self.ent_coef_optimizer: th.optim.Adam | None = None
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        action_dim = self.actor.action_dim
        self.target_entropy = -float(action_dim) if self.target_entropy == "auto" else float(self.target_entropy)
        if isinstance(self.ent_coef, str):
            init_value = self._initial_auto_ent_coef(self.ent_coef)
            self.log_ent_coef = th.log(th.full((1,), init_value, device=self.device)).requires_grad_(True)
            self.ent_coef_optimizer = th.optim.Adam([self.log_ent_coef], lr=self.lr_schedule(1))
        else:
            if not float(self.ent_coef) >= 0:
                raise ValueError(f"ent_coef={self.ent_coef!r}: a fixed beta must be >= 0 (or use 'auto').")
            self.ent_coef_tensor = th.tensor(float(self.ent_coef), device=self.device)

    @staticmethod
    def _initial_auto_ent_coef(ent_coef: str) -> float:
        """``"auto"`` -> 1.0, ``"auto_0.1"`` -> 0.1 (SB3's convention)."""
        name, _, value = ent_coef.partition("_")
        try:
            init_value = float(value) if value else 1.0
        except ValueError:
            init_value = -1.0
        if name != "auto" or not init_value > 0:
            raise ValueError(f"ent_coef={ent_coef!r}: use 'auto', 'auto_<initial value > 0>' (e.g. 'auto_0.1') or a float.")
        return init_value

    _guarded_losses: ClassVar[dict[str, str]] = {
        **EnsembleCriticAlgorithm._guarded_losses,
        "ent_coef_loss": "entropy coefficient loss",
    }

    def _optimizers(self) -> list[th.optim.Optimizer]:
        optimizers = super()._optimizers()
        return optimizers if self.ent_coef_optimizer is None else [*optimizers, self.ent_coef_optimizer]

    def _gradient_step(self, data: ReplayBufferSamples | DictReplayBufferSamples, lr: th.Tensor) -> dict[str, th.Tensor]:
        with th.no_grad():
            next_actions, _ = self.actor.action_log_prob(data.next_observations)
        critic_loss, q_mean = self._critic_step(data, next_actions, lr)

        beta = self._current_ent_coef()  # the actor step uses beta from before this step's entropy update
        actor_loss, log_prob = self._actor_loss(data.observations, beta)
        stats = {"critic_loss": critic_loss, "q_mean": q_mean, "ent_coef": beta.reshape(())}
        if self.log_ent_coef is not None and self.ent_coef_optimizer is not None:
            ent_coef_loss = entropy_coef_loss(self.log_ent_coef, log_prob.detach(), float(self.target_entropy))
            stats["ent_coef_loss"] = self._optimizer_step(self.ent_coef_optimizer, ent_coef_loss, lr)
        stats["actor_loss"] = self._optimizer_step(self.actor.optimizer, actor_loss, lr)
        self._update_target()
        stats["log_prob_per_dim"] = log_prob.detach().mean() / self.actor.action_dim
        return stats

    def _current_ent_coef(self) -> th.Tensor:
        return self.ent_coef_tensor if self.log_ent_coef is None else self.log_ent_coef.detach().exp()

    def _actor_loss(self, obs: Any, beta: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """The actor loss and the log-probabilities of its actions; VQL adds the fit of its inference network."""
        if isinstance(self.actor, VQLActor):
            actions, log_prob, z, features = self.actor.sample_with_latent(obs)
            loss = max_entropy_actor_loss(self.critic(obs, actions), log_prob, beta)
            inference_nll = -self.actor.inference_log_prob(features.detach(), actions.detach(), z.detach()).mean()
            return loss + self.inference_coef * inference_nll, log_prob
        actions, log_prob = self.actor.action_log_prob(obs)
        return max_entropy_actor_loss(self.critic(obs, actions), log_prob, beta), log_prob

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "log_ent_coef", "ent_coef_optimizer", "ent_coef_tensor"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, _ = super()._get_torch_save_params()
        if self.ent_coef_optimizer is not None:
            return [*state_dicts, "ent_coef_optimizer"], ["log_ent_coef"]
        return state_dicts, ["ent_coef_tensor"]


class SACLiteThesis(ThesisConfiguration, SACLite):
    """
    SACLite with the thesis' configuration (section 3.2), which was SACLite's default until the saclite_recipe_1e5
    suite: learning rate 3e-4, tau 0.005 and an actor without normalization (``actor_norm=None``), where
    :class:`SACLite` has 1e-3, 0.02 and a GroupNorm actor. Otherwise the same algorithm and model: a file saved by
    either loads into both. The arguments are :class:`SACLite`'s. In the RL Zoo: ``--algo saclite_thesis``.
    """
