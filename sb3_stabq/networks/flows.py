"""State-conditioned RealNVP (Dinh et al. 2016) for the CNF actor of thesis 2.1.2."""

from __future__ import annotations

import torch as th
from torch import nn

from sb3_stabq.networks.layers import float32_output, normalized_mlp, orthogonal_linear


class ConditionalAffineCoupling(nn.Module):
    """
    RealNVP affine coupling conditioned on a context c (the state features):
    ``x[b] = z[b] * exp(s(z[a], c)) + t(z[a], c)``, ``x[a] = z[a]``, with ``a`` the kept and ``b`` the
    transformed coordinates. ``s = tanh(.)`` keeps each layer's scale in [1/e, e]. With a one-dimensional
    variable nothing is kept: the coordinate is scaled and shifted as a function of the context alone.

    :param dim: dimension of the variable
    :param context_dim: dimension of the context
    :param transformed: boolean mask of the coordinates this layer transforms
    :param hidden: hidden widths of the scale/shift network
    """

    transformed: th.Tensor

    def __init__(self, dim: int, context_dim: int, transformed: th.Tensor, hidden: list[int]) -> None:
        super().__init__()
        self.register_buffer("transformed", transformed.float())
        self.net = nn.Sequential(normalized_mlp(dim + context_dim, hidden), orthogonal_linear(hidden[-1], 2 * dim, gain=1.0))

    def _scale_shift(self, kept: th.Tensor, context: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        hidden, output = self.net
        log_scale, shift = float32_output(output, hidden(th.cat([kept, context], dim=-1))).chunk(2, dim=-1)
        return th.tanh(log_scale) * self.transformed, shift * self.transformed

    def forward(self, z: th.Tensor, context: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """:return: ``x`` and ``log |det dx/dz|``"""
        log_scale, shift = self._scale_shift(z * (1.0 - self.transformed), context)
        return z * th.exp(log_scale) + shift, log_scale.sum(dim=-1)

    def inverse(self, x: th.Tensor, context: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """:return: ``z`` and ``log |det dx/dz|`` (of the forward map, at that z)"""
        log_scale, shift = self._scale_shift(x * (1.0 - self.transformed), context)
        return (x - shift) * th.exp(-log_scale), log_scale.sum(dim=-1)


class ConditionalRealNVP(nn.Module):
    """
    ``n_layers`` couplings with alternating masks: an invertible map ``x = g(z | c)`` with exact log-determinant.

    :param dim: dimension of the variable
    :param context_dim: dimension of the context
    :param n_layers: number of coupling layers
    :param hidden: hidden widths of each coupling's scale/shift network
    """

    def __init__(self, dim: int, context_dim: int, n_layers: int, hidden: list[int]) -> None:
        super().__init__()
        if n_layers < 1:
            raise ValueError(f"n_flow_layers={n_layers}: a flow needs at least one coupling layer.")
        parity = th.arange(dim) % 2
        masks = [th.ones(dim, dtype=th.bool) if dim == 1 else parity == (k % 2) for k in range(n_layers)]
        self.layers = nn.ModuleList(ConditionalAffineCoupling(dim, context_dim, mask, hidden) for mask in masks)

    def forward(self, z: th.Tensor, context: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """:return: ``x = g(z|c)`` and ``log |det dg/dz|``"""
        log_det = th.zeros(z.shape[:-1], device=z.device, dtype=z.dtype)
        for layer in self.layers:
            z, layer_log_det = layer(z, context)
            log_det = log_det + layer_log_det
        return z, log_det

    def inverse(self, x: th.Tensor, context: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """:return: ``z = g^{-1}(x|c)`` and ``log |det dg/dz|`` at that z"""
        log_det = th.zeros(x.shape[:-1], device=x.device, dtype=x.dtype)
        for layer in reversed(self.layers):
            assert isinstance(layer, ConditionalAffineCoupling)
            x, layer_log_det = layer.inverse(x, context)
            log_det = log_det + layer_log_det
        return x, log_det
