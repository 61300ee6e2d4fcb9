"""Log-densities of the stochastic actors (thesis 2.1.2), each a short function of tensors.

All actions live in SB3's squashed space [-1, 1]; every density is with respect to Lebesgue measure there.
"""

from __future__ import annotations

import math

import torch as th
import torch.nn.functional as F

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def gaussian_log_prob(x: th.Tensor, mean: th.Tensor, log_std: th.Tensor) -> th.Tensor:
    """``log N(x; mean, exp(log_std)^2)`` of a diagonal Gaussian, summed over the last dimension."""
    return (-0.5 * ((x - mean) * th.exp(-log_std)).square() - log_std - _HALF_LOG_2PI).sum(dim=-1)


def tanh_log_abs_det_jacobian(z: th.Tensor) -> th.Tensor:
    """``sum log |d tanh(z) / dz| = sum log(1 - tanh(z)^2)``, computed stably as ``2 (log 2 - z - softplus(-2z))``."""
    return (2.0 * (math.log(2.0) - z - F.softplus(-2.0 * z))).sum(dim=-1)


def squashed_gaussian_log_prob(z: th.Tensor, mean: th.Tensor, log_std: th.Tensor) -> th.Tensor:
    """
    Log-density of ``a = tanh(z)``, ``z ~ N(mean, std^2)`` (thesis 2.1.2, SAC's policy):
    ``log pi(a|s) = log N(z) - sum log(1 - tanh(z)^2)``.
    """
    return gaussian_log_prob(z, mean, log_std) - tanh_log_abs_det_jacobian(z)


def atanh_preimage(actions: th.Tensor) -> th.Tensor:
    """``z = atanh(a)``, with ``a`` clamped just inside (-1, 1) so that boundary actions stay finite."""
    eps = th.finfo(actions.dtype).eps
    return th.atanh(actions.clamp(-1.0 + eps, 1.0 - eps))
