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

from sb3_stabq.networks import matmul, native

NormType = Literal["group", "layer"] | None
NORM_TYPES = ("group", "layer", None)
HIDDEN_GAIN = math.sqrt(2.0)
NORM_EPS = 1e-5


def group_count(width: int, norm_groups: int | None = None) -> int:
    """
    The number of groups of a GroupNorm over ``width`` features.

    ``norm_groups=None`` (the default) applies the thesis' rule (section 3.3: "16 groups because the size of the
    layer is 256, whose square root is 16"): the divisor of ``width`` nearest its square root, with at least two
    features per group; the larger divisor on a tie. 256 -> 16 groups of 16, 400 -> 20 of 20, 300 -> 15 of 20,
    64 -> 8 of 8, 16 -> 4 of 4, 12 -> 3 of 4, 8 -> 2 of 4, a prime width -> 1 group (LayerNorm).
    An int is used as given for every layer: it must divide each width into groups of at least two features.
    A group of one feature always normalizes to 0 (the layer would output a constant), so it is an error.

    :param width: features of the layer
    :param norm_groups: ``None`` for the rule above, or the number of groups
    """
    if width < 2:
        raise ValueError(
            f"A normalized layer of width {width} would output only zeros (a group of one feature normalizes to 0): "
            "use a width of at least 2 or no normalization (critic_norm=None / actor_norm=None)."
        )
    if norm_groups is None:
        divisors = [g for g in range(1, width // 2 + 1) if width % g == 0]
        return min(divisors, key=lambda g: (abs(g - math.sqrt(width)), -g))
    if norm_groups < 1 or width % norm_groups != 0 or width // norm_groups < 2:
        raise ValueError(
            f"norm_groups={norm_groups} cannot split a layer of width {width} into groups of at least 2 features: "
            f"use norm_groups=None to pick each layer's groups by the thesis' rule ({group_count(width)} for width "
            f"{width}), or a divisor of every width of net_arch that leaves at least 2 features per group."
        )
    return norm_groups


class FeatureGroupNorm(nn.Module):
    """
    GroupNorm over the last dimension of a tensor of any rank, without affine parameters.

    ``torch.nn.GroupNorm`` normalizes dimension 1, which is the batch dimension of the critic
    ensemble's ``(n_critics, batch, width)`` activations; this layer normalizes the features instead.
    ``n_groups=1`` is LayerNorm. In the eager update, groups of 16 features over a multiple of 256 (the thesis'
    width-256 critic) run the native kernel of :mod:`sb3_stabq.networks.native` on float32 CPU tensors where it is
    available; everything else, and the compiled update, runs ``F.layer_norm`` over the groups. Both compute the same
    formula.

    :param width: number of features
    :param n_groups: number of groups the features are split into; ``None`` for the rule of :func:`group_count`
    """

    def __init__(self, width: int, n_groups: int | None) -> None:
        super().__init__()
        self.width = width
        self.n_groups = group_count(width, n_groups)
        self.native = native.applies(width, self.n_groups)

    def forward(self, x: th.Tensor) -> th.Tensor:
        if self.native and native.runs_here(x):
            return native.group_norm16(x, NORM_EPS)
        grouped = x.unflatten(-1, (self.n_groups, self.width // self.n_groups))
        return F.layer_norm(grouped, grouped.shape[-1:], eps=NORM_EPS).flatten(-2)

    def extra_repr(self) -> str:
        return f"width={self.width}, n_groups={self.n_groups}, eps={NORM_EPS}, affine=False"


def float32_output(layer: nn.Module, x: th.Tensor) -> th.Tensor:
    """``layer(x)``, computed in float32 also under the bfloat16 autocast of ``precision="bf16"``. For the output
    layers of every network (Q-values, the actor's pre-tanh action, a Gaussian's mean and log-std, a coupling's
    scale and shift), whose results feed tanh, log-densities and the TD error. In bfloat16 ``tanh(x)`` rounds to
    exactly +-1 from ``|x|`` of about 3.5 on, where its gradient is then exactly 0: a saturated actor stopped learning
    (``benchmarks/results/bf16_1e5``). These layers are a small share of the matrix products. Outside autocast this is
    ``layer(x)``, the same computation."""
    if not th.is_autocast_enabled(x.device.type):
        return layer(x)
    with th.autocast(x.device.type, enabled=False):
        return layer(x.float())


def make_norm(norm: NormType, width: int, n_groups: int | None = None) -> nn.Module:
    """
    The normalization that follows a hidden Linear layer.

    :param norm: ``"group"`` (GroupNorm, groups by :func:`group_count`), ``"layer"`` (LayerNorm) or ``None``
    :param width: width of the layer being normalized
    :param n_groups: groups for ``"group"``: ``None`` for the thesis' rule, or a number
    """
    if norm == "group":
        return FeatureGroupNorm(width, n_groups)
    if norm == "layer":
        return FeatureGroupNorm(width, 1)
    if norm is None:
        return nn.Identity()
    raise ValueError(f"Unknown normalization {norm!r}: use one of 'group', 'layer' or None.")


class Linear(nn.Linear):
    """``nn.Linear`` whose float32 CPU product runs through oneDNN where it is available
    (:mod:`sb3_stabq.networks.matmul`)."""

    def __init__(self, in_features: int, out_features: int) -> None:
        super().__init__(in_features, out_features)
        self.onednn = matmul.available()

    def forward(self, x: th.Tensor) -> th.Tensor:
        if self.onednn and x.dim() == 2 and matmul.runs_here(x):
            return matmul.linear(x, self.weight, self.bias)
        return F.linear(x, self.weight, self.bias)


def orthogonal_linear(in_features: int, out_features: int, gain: float = HIDDEN_GAIN) -> Linear:
    """A :class:`Linear` with orthogonal weights of the given gain and zero bias (thesis 3.2)."""
    layer = Linear(in_features, out_features)
    nn.init.orthogonal_(layer.weight, gain=gain)
    nn.init.zeros_(layer.bias)
    return layer


def normalized_mlp(input_dim: int, net_arch: list[int], norm: NormType = None, n_groups: int | None = None) -> nn.Sequential:
    """
    Hidden layers ``Linear -> Norm -> ReLU`` for each width in ``net_arch`` (no output layer).

    :param input_dim: size of the input
    :param net_arch: widths of the hidden layers
    :param norm: normalization after each Linear, see :func:`make_norm`
    :param n_groups: groups of the GroupNorm (``None``: the rule of :func:`group_count`)
    """
    layers: list[nn.Module] = []
    for width in net_arch:
        layers += [orthogonal_linear(input_dim, width), make_norm(norm, width, n_groups), nn.ReLU()]
        input_dim = width
    return nn.Sequential(*layers)
