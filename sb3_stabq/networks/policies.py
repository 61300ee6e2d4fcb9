"""Policy base shared by the algorithms: an actor plus the normalized critic ensemble and its target."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    CombinedExtractor,
    FlattenExtractor,
    NatureCNN,
    get_actor_critic_arch,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_stabq.networks.actors import ActorArch, MlpActorBase
from sb3_stabq.networks.critics import EnsembleCritic
from sb3_stabq.networks.ensemble import RESIDUAL_WIDTHS, CriticArch
from sb3_stabq.networks.layers import NormType

DEFAULT_NET_ARCH = [256, 256]
# Layers whose forward is the same in train and eval mode (unlike dropout or batch norm).
_MODE_INDEPENDENT_TYPES = (
    nn.Linear,
    nn.ReLU,
    nn.Tanh,
    nn.Identity,
    nn.Flatten,
    nn.Conv2d,
    nn.Sequential,
    nn.ModuleList,
    nn.ModuleDict,
    FlattenExtractor,
    CombinedExtractor,
    NatureCNN,
)


def _mode_independent(module: nn.Module) -> bool:
    """Whether ``module`` itself computes the same in train and eval mode (sb3_stabq's modules all do)."""
    return isinstance(module, _MODE_INDEPENDENT_TYPES) or type(module).__module__.startswith("sb3_stabq.")


class EnsembleCriticPolicy(BasePolicy):
    """
    An actor (of the subclass's ``actor_class``) and an :class:`EnsembleCritic`, with an EMA target copy of the
    critic when ``use_target_critic`` (the algorithm sets it from ``tau < 1``).

    :param observation_space: observation space
    :param action_space: action space
    :param lr_schedule: learning rate schedule
    :param net_arch: hidden widths, a list for both networks or ``dict(pi=[...], qf=[...])``; default [256, 256]
    :param features_extractor_class: features extractor; ``None`` takes the policy's default
        (``FlattenExtractor``; ``CombinedExtractor`` for the MultiInput policies, ``NatureCNN`` for the Cnn ones)
    :param features_extractor_kwargs: its keyword arguments
    :param normalize_images: whether to divide image observations by 255
    :param optimizer_class: optimizer of actor and critic (Adam)
    :param optimizer_kwargs: its keyword arguments, without the learning rate
    :param n_critics: critics in the ensemble; the TD target takes their minimum
    :param critic_norm: ``"group"`` (default), ``"layer"`` or ``None`` after every hidden Linear of the critic
    :param norm_groups: groups of every GroupNorm; ``None`` (default) picks each layer's by the thesis' rule,
        the divisor of its width nearest the square root (16 for width 256, thesis 3.3; see ``group_count``)
    :param critic_arch: ``"mlp"`` or ``"residual"`` (thesis 2.2, ``n_blocks`` blocks of widths 2048/1024)
    :param n_blocks: residual blocks
    :param residual_widths: (inner, block) widths of a residual block
    :param use_target_critic: keep an EMA copy of the critic for the TD target (set by the algorithm from tau)
    :param actor_norm: normalization of the actor's hidden layers (``None`` by default, as in the thesis)
    :param actor_arch: ``"mlp"`` or ``"residual"`` (thesis 2.2: the deterministic and squashed-Gaussian actors
        "scaled up with the residual blocks just like the critic", ``n_blocks`` blocks of ``residual_widths``)
    :param actor_kwargs: further arguments of ``actor_class`` (``n_flow_layers`` for CNF, ``latent_dim`` for VQL)
    :param share_features_extractor: as in SB3's TD3/SAC: the critic uses the actor's features extractor, which
        then learns from the actor loss only (the critic computes its features without gradient); the target
        critic keeps its own EMA copy. ``False`` (default): actor and critic each have their own.
    """

    default_features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor
    actor_class: type[MlpActorBase]
    actor: MlpActorBase
    critic: EnsembleCritic
    critic_target: EnsembleCritic | None

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        features_extractor_class: type[BaseFeaturesExtractor] | None = None,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        critic_norm: NormType = "group",
        norm_groups: int | None = None,
        critic_arch: CriticArch = "mlp",
        n_blocks: int = 1,
        residual_widths: tuple[int, int] = RESIDUAL_WIDTHS,
        use_target_critic: bool = True,
        actor_norm: NormType = None,
        actor_kwargs: dict[str, Any] | None = None,
        share_features_extractor: bool = False,
        actor_arch: ActorArch = "mlp",
    ) -> None:
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class or self.default_features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
            normalize_images=normalize_images,
        )
        self.net_arch = DEFAULT_NET_ARCH if net_arch is None else net_arch
        self.actor_net_arch, critic_net_arch = get_actor_critic_arch(self.net_arch)
        self.norm_groups = norm_groups
        self.use_target_critic = use_target_critic
        self.actor_norm = actor_norm
        self.actor_arch = actor_arch
        self.actor_kwargs = actor_kwargs or {}
        self.share_features_extractor = share_features_extractor
        self.critic_kwargs: dict[str, Any] = {
            "observation_space": self.observation_space,
            "action_space": self.action_space,
            "net_arch": critic_net_arch,
            "normalize_images": normalize_images,
            "n_critics": n_critics,
            "critic_norm": critic_norm,
            "norm_groups": norm_groups,
            "critic_arch": critic_arch,
            "n_blocks": n_blocks,
            "residual_widths": tuple(residual_widths),
        }
        self._build(lr_schedule)

    def make_actor(self) -> MlpActorBase:
        """Build the actor, with its own features extractor."""
        actor_kwargs = self._update_features_extractor(
            {
                "observation_space": self.observation_space,
                "action_space": self.action_space,
                "net_arch": self.actor_net_arch,
                "actor_norm": self.actor_norm,
                "norm_groups": self.norm_groups,
                "normalize_images": self.normalize_images,
                "actor_arch": self.actor_arch,
                "n_blocks": self.critic_kwargs["n_blocks"],
                "residual_widths": self.critic_kwargs["residual_widths"],
                **self.actor_kwargs,
            }
        )
        return self.actor_class(**actor_kwargs).to(self.device)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> EnsembleCritic:
        """Build a critic ensemble, with its own features extractor unless ``features_extractor`` is given."""
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return EnsembleCritic(**critic_kwargs, share_features_extractor=features_extractor is not None).to(self.device)

    def _build(self, lr_schedule: Schedule) -> None:
        self.actor = self.make_actor()
        self.actor.optimizer = self.optimizer_class(self.actor.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]
        if self.share_features_extractor:
            self.critic = self.make_critic(features_extractor=self.actor.features_extractor)
            # The shared extractor is trained by the actor's optimizer only (as in SB3's TD3/SAC).
            critic_parameters = [p for name, p in self.critic.named_parameters() if "features_extractor" not in name]
        else:
            self.critic = self.make_critic()
            critic_parameters = list(self.critic.parameters())
        self.critic.optimizer = self.optimizer_class(critic_parameters, lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]
        self._mode_dependent = not all(_mode_independent(module) for module in self.modules())
        self.critic_target = None
        if self.use_target_critic:
            self.critic_target = self.make_critic()
            self.critic_target.load_state_dict(self.critic.state_dict())
            self.critic_target.set_training_mode(False)
            self.critic_target.requires_grad_(False)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        critic_kwargs = self.critic_kwargs
        data.update(
            net_arch=self.net_arch,
            lr_schedule=self._dummy_schedule,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
            features_extractor_class=self.features_extractor_class,
            features_extractor_kwargs=self.features_extractor_kwargs,
            use_target_critic=self.use_target_critic,
            actor_norm=self.actor_norm,
            actor_kwargs=self.actor_kwargs,
            share_features_extractor=self.share_features_extractor,
            actor_arch=self.actor_arch,
            **{
                key: critic_kwargs[key]
                for key in ("n_critics", "critic_norm", "norm_groups", "critic_arch", "n_blocks", "residual_widths")
            },
        )
        return data

    def forward(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict(observation, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.actor._predict(observation, deterministic=deterministic)

    def set_training_mode(self, mode: bool) -> None:
        # SB3 switches modes twice per environment step; with no mode-dependent layer that is wasted work.
        if self._mode_dependent:
            self.actor.set_training_mode(mode)
            self.critic.set_training_mode(mode)
        self.training = mode
