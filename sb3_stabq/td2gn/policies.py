"""Policies of TD2GN: a deterministic tanh actor and the normalized twin-critic ensemble."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor
from stable_baselines3.common.type_aliases import PyTorchObs

from sb3_stabq.common.layers import NormType, normalized_mlp, orthogonal_linear
from sb3_stabq.common.policies import EnsembleCriticPolicy


class DeterministicActor(BasePolicy):
    """
    The actor mu(s) = tanh(f(s)) of DDPG/TD3, with optional normalization of its hidden layers.
    Orthogonal init with gain sqrt(2), the output layer with gain 1 (thesis 3.2).

    :param observation_space: observation space
    :param action_space: action space
    :param net_arch: hidden widths
    :param features_extractor: network that turns observations into features
    :param features_dim: size of the features
    :param actor_norm: ``None`` (default), ``"group"`` or ``"layer"``
    :param norm_groups: groups of the GroupNorm
    :param normalize_images: whether to divide image observations by 255
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        actor_norm: NormType = None,
        norm_groups: int = 16,
        normalize_images: bool = True,
    ) -> None:
        super().__init__(
            observation_space,
            action_space,
            features_extractor=features_extractor,
            normalize_images=normalize_images,
            squash_output=True,
        )
        self.net_arch = net_arch
        self.features_dim = features_dim
        self.actor_norm = actor_norm
        self.norm_groups = norm_groups
        self.latent = normalized_mlp(features_dim, net_arch, actor_norm, norm_groups)
        self.mu = orthogonal_linear(net_arch[-1] if net_arch else features_dim, get_action_dim(action_space), gain=1.0)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch,
            features_dim=self.features_dim,
            actor_norm=self.actor_norm,
            norm_groups=self.norm_groups,
            features_extractor=self.features_extractor,
        )
        return data

    def forward(self, obs: th.Tensor) -> th.Tensor:
        """:return: mu(s) in [-1, 1]"""
        return th.tanh(self.mu(self.latent(self.extract_features(obs, self.features_extractor))))

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        # Exploration noise is added by the algorithm; the policy itself is deterministic.
        return self(observation)


class TD2GNPolicy(EnsembleCriticPolicy):
    """
    Actor and normalized critic ensemble of TD2GN. Every argument of :class:`EnsembleCriticPolicy`, plus:

    :param actor_norm: normalization of the actor's hidden layers (``None`` by default, as in the thesis)
    """

    actor: DeterministicActor

    def __init__(self, *args: Any, actor_norm: NormType = None, **kwargs: Any) -> None:
        self.actor_norm = actor_norm  # read by make_actor() during the base class's __init__
        super().__init__(*args, **kwargs)

    def make_actor(self) -> DeterministicActor:
        actor_kwargs = self._update_features_extractor(
            {
                "observation_space": self.observation_space,
                "action_space": self.action_space,
                "net_arch": self.actor_arch,
                "actor_norm": self.actor_norm,
                "norm_groups": self.norm_groups,
                "normalize_images": self.normalize_images,
            }
        )
        return DeterministicActor(**actor_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(actor_norm=self.actor_norm)
        return data


MlpPolicy = TD2GNPolicy


class MultiInputPolicy(TD2GNPolicy):
    """:class:`TD2GNPolicy` for Dict observations (``CombinedExtractor``), e.g. with ``HerReplayBuffer``."""

    def __init__(
        self, *args: Any, features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor, **kwargs: Any
    ) -> None:
        super().__init__(*args, features_extractor_class=features_extractor_class, **kwargs)
