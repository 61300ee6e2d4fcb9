"""The critic ensemble: ``n_critics`` Q-networks evaluated as one batched computation.

Each layer stores the weights of all members stacked, ``(n_members, in, out)``, and computes every member
with one batched matmul, so an ensemble of two costs one kernel call per layer instead of two modules.
The output of the ensemble has shape ``(n_members, batch, 1)``.
"""

from __future__ import annotations

from typing import Literal

import torch as th
from torch import nn

from sb3_stabq.networks import matmul
from sb3_stabq.networks.layers import HIDDEN_GAIN, NormType, float32_output, make_norm

CriticArch = Literal["mlp", "residual"]
RESIDUAL_WIDTHS = (2048, 1024)


class EnsembleLinear(nn.Module):
    """
    ``n_members`` independent Linear layers applied in one batched matmul (one oneDNN product per member where
    :mod:`sb3_stabq.networks.matmul` is available).

    ``weight[i]`` is member ``i``'s weight as ``(in_features, out_features)``: member ``i`` computes
    ``x @ weight[i] + bias[i]``. Each member is initialized orthogonally with ``gain`` and zero bias.

    :param n_members: number of members
    :param in_features: input size
    :param out_features: output size
    :param gain: orthogonal initialization gain
    """

    def __init__(self, n_members: int, in_features: int, out_features: int, gain: float = HIDDEN_GAIN) -> None:
        super().__init__()
        self.n_members = n_members
        self.in_features = in_features
        self.out_features = out_features
        self.weight = nn.Parameter(th.empty(n_members, in_features, out_features))
        self.bias = nn.Parameter(th.zeros(n_members, 1, out_features))
        self.onednn = matmul.available()
        for member_weight in self.weight.data:
            # orthogonal_ on the (out, in) view, as nn.Linear stores it
            nn.init.orthogonal_(member_weight.T, gain=gain)

    def forward(self, x: th.Tensor) -> th.Tensor:
        """
        :param x: ``(batch, in)`` shared by all members, or ``(n_members, batch, in)``
        :return: ``(n_members, batch, out)``
        """
        if self.onednn and matmul.runs_here(x):
            return matmul.ensemble_linear(x, self.weight, self.bias)
        if x.dim() == 2:
            x = x.expand(self.n_members, *x.shape)
        return th.baddbmm(self.bias, x, self.weight)

    def extra_repr(self) -> str:
        return f"n_members={self.n_members}, in_features={self.in_features}, out_features={self.out_features}"


def _normalized_layer(
    n_members: int, in_features: int, out_features: int, norm: NormType, n_groups: int | None
) -> list[nn.Module]:
    """``EnsembleLinear -> Norm -> ReLU``."""
    return [EnsembleLinear(n_members, in_features, out_features), make_norm(norm, out_features, n_groups), nn.ReLU()]


class EnsembleMLP(nn.Module):
    """
    ``n_members`` Q-networks ``[Linear -> Norm -> ReLU] * len(net_arch) -> Linear(1)``, batched.

    :param n_members: number of critics
    :param input_dim: size of the (features, action) input
    :param net_arch: hidden widths
    :param norm: ``"group"``, ``"layer"`` or ``None``
    :param n_groups: groups of the GroupNorm (``None``: the thesis' rule, see ``group_count``)
    """

    def __init__(self, n_members: int, input_dim: int, net_arch: list[int], norm: NormType, n_groups: int | None) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for width in net_arch:
            layers += _normalized_layer(n_members, input_dim, width, norm, n_groups)
            input_dim = width
        self.hidden = nn.Sequential(*layers)
        self.head = EnsembleLinear(n_members, input_dim, 1)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return float32_output(self.head, self.hidden(x))


class EnsembleResidualBlock(nn.Module):
    """
    The residual block of thesis figure 2.1: ``x + f(x)`` with
    ``f = [Linear(1024 -> 2048) -> Norm -> ReLU] -> [Linear(2048 -> 1024) -> Norm -> ReLU]``.

    :param n_members: number of critics
    :param widths: (inner width, block width), ``(2048, 1024)`` in the thesis
    :param norm: ``"group"``, ``"layer"`` or ``None``
    :param n_groups: groups of the GroupNorm (``None``: the thesis' rule, see ``group_count``)
    """

    def __init__(self, n_members: int, widths: tuple[int, int], norm: NormType, n_groups: int | None) -> None:
        super().__init__()
        inner, outer = widths
        self.branch = nn.Sequential(
            *_normalized_layer(n_members, outer, inner, norm, n_groups),
            *_normalized_layer(n_members, inner, outer, norm, n_groups),
        )

    def forward(self, x: th.Tensor) -> th.Tensor:
        return x + self.branch(x)


def residual_trunk(
    n_members: int, input_dim: int, n_blocks: int, norm: NormType, n_groups: int | None, widths: tuple[int, int]
) -> nn.Sequential:
    """
    The hidden part of thesis section 2.2's scaled networks: ``Linear -> Norm -> ReLU`` from the input to the block
    width, then ``n_blocks`` residual blocks (:class:`EnsembleResidualBlock`); output ``(n_members, batch, widths[1])``.
    """
    if n_blocks < 1:
        raise ValueError(f"a residual network (critic_arch/actor_arch='residual') needs n_blocks >= 1, got {n_blocks}.")
    return nn.Sequential(
        *_normalized_layer(n_members, input_dim, widths[1], norm, n_groups),
        *(EnsembleResidualBlock(n_members, widths, norm, n_groups) for _ in range(n_blocks)),
    )


class ResidualMLP(nn.Module):
    """
    The residual trunk of one network (the actors of thesis 2.2: "scaled up with the residual blocks just like the
    critic"): ``(batch, input_dim) -> (batch, widths[1])``.

    :param input_dim: size of the input (the features)
    :param n_blocks: residual blocks
    :param norm: ``"group"``, ``"layer"`` or ``None``
    :param n_groups: groups of the GroupNorm (``None``: the thesis' rule)
    :param widths: (inner width, block width) of a block
    """

    def __init__(
        self, input_dim: int, n_blocks: int, norm: NormType, n_groups: int | None, widths: tuple[int, int] = RESIDUAL_WIDTHS
    ) -> None:
        super().__init__()
        self.trunk = residual_trunk(1, input_dim, n_blocks, norm, n_groups, widths)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return self.trunk(x).squeeze(0)


class EnsembleResidualMLP(nn.Module):
    """
    The scaled critic of thesis section 2.2: the input is projected once to the block width
    (``Linear -> Norm -> ReLU``), then ``n_blocks`` residual blocks, then ``Linear(1)``.
    No spectral norm (the thesis found it stopped learning).

    :param n_members: number of critics
    :param input_dim: size of the (features, action) input
    :param n_blocks: number of residual blocks
    :param norm: ``"group"``, ``"layer"`` or ``None``
    :param n_groups: groups of the GroupNorm (``None``: the thesis' rule, see ``group_count``)
    :param widths: (inner width, block width) of a block
    """

    def __init__(
        self,
        n_members: int,
        input_dim: int,
        n_blocks: int,
        norm: NormType,
        n_groups: int | None,
        widths: tuple[int, int] = RESIDUAL_WIDTHS,
    ) -> None:
        super().__init__()
        self.hidden = residual_trunk(n_members, input_dim, n_blocks, norm, n_groups, widths)
        self.head = EnsembleLinear(n_members, widths[1], 1)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return float32_output(self.head, self.hidden(x))
