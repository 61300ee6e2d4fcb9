"""The normalized critic ensemble as an SB3 model (features extractor + batched Q-networks)."""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from sb3_stabq.networks.ensemble import RESIDUAL_WIDTHS, CriticArch, EnsembleMLP, EnsembleResidualMLP
from sb3_stabq.networks.layers import NORM_TYPES, NormType


class EnsembleCritic(BaseModel):
    """
    ``n_critics`` Q-functions Q_i(s, a) computed together, returning ``(n_critics, batch, 1)``.

    :param observation_space: observation space
    :param action_space: action space
    :param net_arch: hidden widths (``critic_arch="mlp"``)
    :param features_extractor: network that turns observations into features
    :param features_dim: size of the features
    :param n_critics: ensemble size (2 = twin critics, 1 = DDPG / AQL)
    :param critic_norm: ``"group"``, ``"layer"`` or ``None``, after every hidden Linear
    :param norm_groups: groups of the GroupNorm (``None``: the thesis' rule, see ``group_count``)
    :param critic_arch: ``"mlp"`` or ``"residual"`` (thesis 2.2)
    :param n_blocks: residual blocks for ``critic_arch="residual"``
    :param residual_widths: (inner, block) widths of a residual block
    :param normalize_images: whether to divide image observations by 255
    :param share_features_extractor: whether ``features_extractor`` is the actor's; the critic then computes
        its features without gradient, so that only the actor loss trains the extractor (as SB3's TD3/SAC)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        n_critics: int = 2,
        critic_norm: NormType = "group",
        norm_groups: int | None = None,
        critic_arch: CriticArch = "mlp",
        n_blocks: int = 1,
        residual_widths: tuple[int, int] = RESIDUAL_WIDTHS,
        normalize_images: bool = True,
        share_features_extractor: bool = False,
    ) -> None:
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor, normalize_images=normalize_images
        )
        check_critic_config(n_critics, critic_norm, critic_arch)
        self.n_critics = n_critics
        self.share_features_extractor = share_features_extractor
        input_dim = features_dim + get_action_dim(action_space)
        if critic_arch == "mlp":
            self.q_net: EnsembleMLP | EnsembleResidualMLP = EnsembleMLP(
                n_critics, input_dim, net_arch, critic_norm, norm_groups
            )
        else:
            self.q_net = EnsembleResidualMLP(n_critics, input_dim, n_blocks, critic_norm, norm_groups, residual_widths)

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """:return: ``(n_critics, batch, 1)`` Q-values"""
        with th.set_grad_enabled(th.is_grad_enabled() and not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)  # type: ignore[arg-type]
        return self.q_net(th.cat([features, actions], dim=-1))


def check_critic_config(n_critics: int, critic_norm: Any, critic_arch: Any) -> None:
    """Reject a critic configuration that cannot be built, saying what to change."""
    if not isinstance(n_critics, int) or n_critics < 1:
        raise ValueError(f"n_critics={n_critics!r}: the critic ensemble needs at least one critic (n_critics >= 1).")
    if critic_norm not in NORM_TYPES:
        raise ValueError(f"critic_norm={critic_norm!r} is unknown: use 'group', 'layer' or None.")
    if critic_arch not in ("mlp", "residual"):
        raise ValueError(f"critic_arch={critic_arch!r} is unknown: use 'mlp' or 'residual'.")
