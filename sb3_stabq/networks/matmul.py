"""The layers' float32 matrix products on x86-64 CPUs, through oneDNN.

PyTorch multiplies float32 matrices on the CPU with MKL, which picks its kernels by the CPU's vendor: on an AMD CPU
it runs its AVX2 kernels, also where the CPU has AVX-512. oneDNN, which every x86-64 build of PyTorch carries too,
picks by instruction set. On this project's AMD EPYC (family 26, AVX-512) one thread multiplies the critic's layers
(batch 256, widths 256-512) at 57-81 GFLOP/s through MKL and 102-170 through oneDNN
(``benchmarks/results/onednn_matmul.md``, with what it makes of a whole update).

The operators of ``native/onednn_linear.cpp`` (built once, like the GroupNorm kernel of :mod:`.native`) call
``torch.ops.mkldnn._linear_pointwise``, forward and backward:

- :func:`linear`: ``x @ weight.T + bias``, ``nn.Linear``'s layout; gradients ``grad @ weight``, ``grad.T @ x``,
  ``grad.sum(0)``, the same operator on transposed views;
- :func:`ensemble_linear`: member ``i`` computes ``x[i] @ weight[i] + bias[i]``, ``EnsembleLinear``'s layout;
  gradients ``grad[i] @ weight[i].T`` (summed over the members for a shared input), ``x[i].T @ grad[i]``,
  ``grad.sum(1)``.

They are registered with their gradients and their output shapes, so that ``torch.compile`` calls each as one kernel
(Inductor's own lowering of ``_linear_pointwise`` takes only frozen weights, not ones the update trains).

Where they do not apply (:func:`runs_here`: another device or dtype, the bfloat16 autocast of ``precision="bf16"``;
:func:`available`: a CPU that is not x86-64, an Intel CPU unless ``SB3_STABQ_ONEDNN=1``, a PyTorch without oneDNN,
no C++ compiler, or ``SB3_STABQ_ONEDNN=0``), the layers call ``F.linear`` and ``torch.baddbmm``: the same formula,
rounded by another kernel.
"""

from __future__ import annotations

import functools
import os
import platform
from pathlib import Path
from typing import Any

import torch as th

from sb3_stabq.networks import native

SOURCE = Path(native.__file__).with_name("onednn_linear.cpp")


@functools.cache
def available() -> bool:
    """
    Whether the layers multiply through oneDNN in this process (read once, by the first layer's constructor):
    ``SB3_STABQ_ONEDNN=1`` on any x86-64 CPU, ``0`` never, unset on x86-64 CPUs not made by Intel (on Intel CPUs MKL
    runs AVX-512 kernels itself; unmeasured, so MKL stays), and only where :func:`build_operators` succeeds.
    """
    setting = os.environ.get("SB3_STABQ_ONEDNN", "auto")
    if setting == "0":
        return False
    if setting != "1" and native.cpu_vendor() == "GenuineIntel":
        return False
    return build_operators()


@functools.cache
def build_operators() -> bool:
    """Build and register the oneDNN operators: x86-64 and a PyTorch with oneDNN (a failed build warns once)."""
    if platform.machine() not in ("x86_64", "AMD64") or not th.backends.mkldnn.is_available():
        return False
    failure = "the layers multiply through torch's kernels instead (slower here). SB3_STABQ_ONEDNN=0 skips the attempt."
    if not native.build("sb3_stabq_onednn_linear", SOURCE, ["-O3"], failure):
        return False
    _register_gradients_and_shapes()
    return True


@functools.cache
def _register_gradients_and_shapes() -> None:
    for name, fake in (
        ("onednn_linear", _linear_shape),
        ("onednn_ensemble_linear", _ensemble_shape),
        ("onednn_ensemble_linear_backward_input", _backward_input_shape),
        ("onednn_ensemble_linear_backward_weight", _backward_weight_shape),
    ):
        th.library.register_fake(f"sb3_stabq::{name}", fake)
    th.library.register_autograd("sb3_stabq::onednn_linear", _linear_backward, setup_context=_save_inputs)
    th.library.register_autograd("sb3_stabq::onednn_ensemble_linear", _ensemble_backward, setup_context=_save_inputs)


def runs_here(x: th.Tensor) -> bool:
    """Whether a layer's input ``x`` goes through oneDNN (where :func:`available`): a float32 CPU tensor outside an
    autocast."""
    return x.dtype == th.float32 and x.device.type == "cpu" and not th.is_autocast_enabled("cpu")


def linear(x: th.Tensor, weight: th.Tensor, bias: th.Tensor | None) -> th.Tensor:
    """
    ``x @ weight.T + bias`` through oneDNN.

    :param x: ``(batch, in)``, float32 on the CPU; any strides
    :param weight: ``(out, in)``; any strides (a transposed view costs no copy)
    :param bias: ``(out,)`` or ``None``
    :return: ``(batch, out)``
    """
    return th.ops.sb3_stabq.onednn_linear(x, weight, bias)


def ensemble_linear(x: th.Tensor, weight: th.Tensor, bias: th.Tensor) -> th.Tensor:
    """
    ``x[i] @ weight[i] + bias[i]`` for each member ``i`` through oneDNN, one product per member.

    :param x: ``(batch, in)`` shared by all members, or ``(n_members, batch, in)``
    :param weight: ``(n_members, in, out)``
    :param bias: ``(n_members, 1, out)``
    :return: ``(n_members, batch, out)``
    """
    return th.ops.sb3_stabq.onednn_ensemble_linear(x, weight, bias)


def _linear_shape(x: th.Tensor, weight: th.Tensor, bias: th.Tensor | None) -> th.Tensor:
    return x.new_empty((x.shape[0], weight.shape[0]))


def _ensemble_shape(x: th.Tensor, weight: th.Tensor, bias: th.Tensor) -> th.Tensor:
    return x.new_empty((weight.shape[0], x.shape[-2], weight.shape[2]))


def _backward_input_shape(grad: th.Tensor, weight: th.Tensor, shared_input: bool) -> th.Tensor:
    n_members, batch = grad.shape[:2]
    return grad.new_empty((batch, weight.shape[1]) if shared_input else (n_members, batch, weight.shape[1]))


def _backward_weight_shape(grad: th.Tensor, x: th.Tensor) -> th.Tensor:
    return grad.new_empty((grad.shape[0], x.shape[-1], grad.shape[2]))


def _save_inputs(ctx: Any, inputs: tuple[th.Tensor, th.Tensor, th.Tensor | None], output: th.Tensor) -> None:
    x, weight, bias = inputs
    ctx.save_for_backward(x, weight)
    ctx.has_bias = bias is not None


def _linear_backward(ctx: Any, grad: th.Tensor) -> tuple[th.Tensor | None, th.Tensor | None, th.Tensor | None]:
    x, weight = ctx.saved_tensors
    needs_x, needs_weight, needs_bias = ctx.needs_input_grad
    grad_x = linear(grad, weight.t(), None) if needs_x else None  # grad @ weight
    grad_weight = linear(grad.t(), x.t(), None) if needs_weight else None  # grad.T @ x
    grad_bias = grad.sum(0) if ctx.has_bias and needs_bias else None
    return grad_x, grad_weight, grad_bias


def _ensemble_backward(ctx: Any, grad: th.Tensor) -> tuple[th.Tensor | None, th.Tensor | None, th.Tensor | None]:
    x, weight = ctx.saved_tensors
    needs_x, needs_weight, needs_bias = ctx.needs_input_grad
    backward = th.ops.sb3_stabq
    grad_x = backward.onednn_ensemble_linear_backward_input(grad, weight, x.dim() == 2) if needs_x else None
    grad_weight = backward.onednn_ensemble_linear_backward_weight(grad, x) if needs_weight else None
    grad_bias = grad.sum(1, keepdim=True) if needs_bias else None
    return grad_x, grad_weight, grad_bias
