"""The part every actor shares: features extractor, then hidden layers ``Linear -> Norm -> ReLU``."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import PyTorchObs

from sb3_stabq.common.layers import NormType, normalized_mlp


class MlpActorBase(BasePolicy):
    """
    Features extractor and hidden MLP of an actor whose output lies in SB3's squashed space [-1, 1].
    Subclasses add the output layer(s) on ``self.latent_dim_pi`` features.

    :param observation_space: observation space
    :param action_space: action space
    :param net_arch: hidden widths
    :param features_extractor: network that turns observations into features
    :param features_dim: size of the features
    :param actor_norm: ``None`` (default), ``"group"`` or ``"layer"``
    :param norm_groups: groups of the GroupNorm (``None``: the thesis' rule, see ``group_count``)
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
        norm_groups: int | None = None,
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
        self.action_dim = get_action_dim(action_space)
        self.latent = normalized_mlp(features_dim, net_arch, actor_norm, norm_groups)
        self.latent_dim_pi = net_arch[-1] if net_arch else features_dim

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

    def features(self, obs: PyTorchObs) -> th.Tensor:
        """Output of the features extractor."""
        return self.extract_features(obs, self.features_extractor)  # type: ignore[arg-type]
