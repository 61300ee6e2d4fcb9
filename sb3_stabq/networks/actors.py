"""The part every actor shares: features extractor, then hidden layers ``Linear -> Norm -> ReLU``."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import PyTorchObs
from torch import nn

from sb3_stabq.networks.ensemble import RESIDUAL_WIDTHS, ResidualMLP
from sb3_stabq.networks.layers import NormType, normalized_mlp

ActorArch = Literal["mlp", "residual"]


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
    :param actor_arch: ``"mlp"`` (hidden layers ``net_arch``) or ``"residual"`` (thesis 2.2: a projection to the
        block width and ``n_blocks`` residual blocks of ``residual_widths``, as the residual critic; ``net_arch``
        is then unused); only the actors with ``supports_residual``
    :param n_blocks: residual blocks of ``actor_arch="residual"``
    :param residual_widths: (inner, block) widths of a residual block
    """

    supports_residual: ClassVar[bool] = False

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
        actor_arch: ActorArch = "mlp",
        n_blocks: int = 1,
        residual_widths: tuple[int, int] = RESIDUAL_WIDTHS,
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
        self.actor_arch = actor_arch
        self.n_blocks = n_blocks
        self.residual_widths: tuple[int, int] = (int(residual_widths[0]), int(residual_widths[1]))
        self.latent: nn.Module
        if actor_arch == "residual":
            if not self.supports_residual:
                raise ValueError(
                    f"actor_arch='residual' is for the deterministic and squashed-Gaussian actors (thesis 2.2), not "
                    f"{type(self).__name__}: scale a CNF actor with actor_kwargs=dict(n_flow_layers=...), a VQL actor "
                    "with actor_kwargs=dict(latent_dim=...), or use actor_arch='mlp'."
                )
            self.latent = ResidualMLP(features_dim, n_blocks, actor_norm, norm_groups, self.residual_widths)
            self.latent_dim_pi = self.residual_widths[1]
        elif actor_arch == "mlp":
            self.latent = normalized_mlp(features_dim, net_arch, actor_norm, norm_groups)
            self.latent_dim_pi = net_arch[-1] if net_arch else features_dim
        else:
            raise ValueError(f"actor_arch={actor_arch!r} is unknown: use 'mlp' or 'residual'.")

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch,
            features_dim=self.features_dim,
            actor_norm=self.actor_norm,
            norm_groups=self.norm_groups,
            features_extractor=self.features_extractor,
            actor_arch=self.actor_arch,
            n_blocks=self.n_blocks,
            residual_widths=self.residual_widths,
        )
        return data

    def features(self, obs: PyTorchObs) -> th.Tensor:
        """Output of the features extractor."""
        return self.extract_features(obs, self.features_extractor)  # type: ignore[arg-type]
