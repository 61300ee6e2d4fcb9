"""``precision``: the floating-point format of the update's matrix products. ``"fp32"`` (the default) computes
everything in float32; ``"bf16"`` runs the same gradient step under ``torch.autocast(dtype=torch.bfloat16)``, so
that the matrix products (and only they) take bfloat16 inputs, except those of the networks' output layers
(``sb3_stabq.networks.layers.float32_output``), while the weights, their gradients and Adam's moments stay
float32; ``"auto"`` is ``"bf16"`` where the hardware multiplies bfloat16 natively (a CUDA GPU that supports it, a
CPU with AVX512-BF16 or AMX), ``"fp32"`` elsewhere.

A CPU without native bfloat16 emulates it: ``"bf16"`` still runs there, with a warning, because it is much slower
(one eager TD2GN step took 10x its float32 time on an AVX2-only AMD EPYC, ``benchmarks/results/bf16_update.md``);
``"auto"`` picks float32 there.
"""

from __future__ import annotations

import contextlib
import warnings
from typing import Literal

import torch as th

Precision = Literal["fp32", "bf16", "auto"]
PRECISIONS = ("fp32", "bf16", "auto")


def native_bf16(device: th.device) -> bool:
    """Whether ``device`` multiplies bfloat16 matrices in hardware."""
    if device.type == "cuda":
        return bool(th.cuda.is_bf16_supported())
    if device.type == "cpu":
        return bool(th.ops.mkldnn._is_mkldnn_bf16_supported())
    return False


def uses_bf16(precision: str, device: th.device) -> bool:
    """Whether the update runs under bfloat16 autocast; refuses an unknown ``precision``, warns where bf16 is
    emulated."""
    if precision not in PRECISIONS:
        raise ValueError(
            f"precision={precision!r}: use 'fp32' (the default), 'bf16' (bfloat16 matrix products, float32 weights and "
            "optimizer state) or 'auto' (bf16 where the hardware has it)."
        )
    if precision == "fp32":
        return False
    native = native_bf16(device)
    if precision == "bf16" and not native:
        warnings.warn(
            f"precision='bf16' on a {device.type} without native bfloat16 (no AVX512-BF16/AMX, or an unsupported GPU): "
            "it is emulated, and the update runs much slower than in float32. Use precision='auto' to take bf16 only "
            "where the hardware has it.",
            RuntimeWarning,
            stacklevel=4,
        )
        return True
    return native


def autocast(device: th.device, bf16: bool) -> contextlib.AbstractContextManager:
    """The context the gradient step runs in: bfloat16 autocast, or nothing. Autocast's cache of cast weights is off:
    the step updates the critic in place and then evaluates it for the actor's loss, which must see the new weights
    (with the cache it saw the old ones, and the bf16 update was not the fp32 one)."""
    return th.autocast(device.type, dtype=th.bfloat16, cache_enabled=False) if bf16 else contextlib.nullcontext()
