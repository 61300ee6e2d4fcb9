"""Normalized MLP layers and the initialization of thesis section 3.2.

A hidden layer is ``Linear -> Norm -> ReLU`` where ``Norm`` is GroupNorm, LayerNorm or nothing. The
normalization has no learnable affine part and ``eps=1e-5``. Weights are orthogonal with gain ``sqrt(2)``
(the actor's output layer: gain 1) and biases are zero.
"""

from __future__ import annotations

import math
from typing import Literal

import torch as th
import torch.nn.functional as F
from torch import nn

NormType = Literal["group", "layer"] | None
NORM_TYPES = ("group", "layer", None)
HIDDEN_GAIN = math.sqrt(2.0)
NORM_EPS = 1e-5


class FeatureGroupNorm(nn.Module):
    """
    GroupNorm over the last dimension of a tensor of any rank, without affine parameters.

    ``torch.nn.GroupNorm`` normalizes dimension 1, which is the batch dimension of the critic
    ensemble's ``(n_critics, batch, width)`` activations; this layer normalizes the features instead.
    ``n_groups=1`` is LayerNorm.

    :param width: number of features
    :param n_groups: number of groups the features are split into (must divide ``width``)
    """

    def __init__(self, width: int, n_groups: int) -> None:
        super().__init__()
        if n_groups < 1 or width % n_groups != 0:
            raise ValueError(
                f"A normalization with {n_groups} groups cannot split a layer of width {width}: "
                f"choose norm_groups that divides {width} (e.g. 16 for width 256) or a width divisible by {n_groups}."
            )
        self.width = width
        self.n_groups = n_groups

    def forward(self, x: th.Tensor) -> th.Tensor:
        grouped = x.unflatten(-1, (self.n_groups, self.width // self.n_groups))
        return F.layer_norm(grouped, grouped.shape[-1:], eps=NORM_EPS).flatten(-2)

    def extra_repr(self) -> str:
        return f"width={self.width}, n_groups={self.n_groups}, eps={NORM_EPS}, affine=False"


def make_norm(norm: NormType, width: int, n_groups: int = 16) -> nn.Module:
    """
    The normalization that follows a hidden Linear layer.

    :param norm: ``"group"`` (GroupNorm with ``n_groups`` groups), ``"layer"`` (LayerNorm) or ``None``
    :param width: width of the layer being normalized
    :param n_groups: groups for ``"group"``
    """
    if norm == "group":
        return FeatureGroupNorm(width, n_groups)
    if norm == "layer":
        return FeatureGroupNorm(width, 1)
    if norm is None:
        return nn.Identity()
    raise ValueError(f"Unknown normalization {norm!r}: use one of 'group', 'layer' or None.")


def orthogonal_linear(in_features: int, out_features: int, gain: float = HIDDEN_GAIN) -> nn.Linear:
    """``nn.Linear`` with orthogonal weights of the given gain and zero bias (thesis 3.2)."""
    layer = nn.Linear(in_features, out_features)
    nn.init.orthogonal_(layer.weight, gain=gain)
    nn.init.zeros_(layer.bias)
    return layer


def normalized_mlp(input_dim: int, net_arch: list[int], norm: NormType = None, n_groups: int = 16) -> nn.Sequential:
    """
    Hidden layers ``Linear -> Norm -> ReLU`` for each width in ``net_arch`` (no output layer).

    :param input_dim: size of the input
    :param net_arch: widths of the hidden layers
    :param norm: normalization after each Linear, see :func:`make_norm`
    :param n_groups: groups of the GroupNorm
    """
    layers: list[nn.Module] = []
    for width in net_arch:
        layers += [orthogonal_linear(input_dim, width), make_norm(norm, width, n_groups), nn.ReLU()]
        input_dim = width
    return nn.Sequential(*layers)
