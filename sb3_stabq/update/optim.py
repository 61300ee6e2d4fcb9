"""One gradient step of an optimizer as plain tensor code, so that it can be compiled into the update.

``torch.optim.Adam.step`` cannot be traced into one graph with the losses (it breaks the graph on purpose, and
its fused kernel has no compile support), so the package applies Adam's formula itself, on the state that the
``torch.optim`` optimizer owns (``exp_avg``, ``exp_avg_sq``, ``step``): saving, loading and inspecting the
optimizers work as in SB3. The eager path runs the same function.

A step can be skipped from inside the graph: with ``apply=False`` every tensor keeps its value, which is what
``on_non_finite="skip"`` needs without a host-device synchronization per update.
"""

from __future__ import annotations

from typing import Any

import torch as th

TensorState = tuple[list[th.Tensor], list[th.Tensor], list[th.Tensor], list[th.Tensor]]


def supports_tensor_step(optimizer: th.optim.Optimizer) -> bool:
    """Whether :func:`adam_step` computes what ``optimizer.step()`` computes (Adam / AdamW without amsgrad)."""
    if type(optimizer) not in (th.optim.Adam, th.optim.AdamW) or len(optimizer.param_groups) != 1:
        return False
    group = optimizer.param_groups[0]
    return not (group["amsgrad"] or group["maximize"] or group["differentiable"])


def adam_state(optimizer: th.optim.Optimizer) -> TensorState:
    """
    The parameters of ``optimizer`` (one parameter group) and their Adam state ``(exp_avg, exp_avg_sq, step)``,
    created as ``torch.optim.Adam`` creates it (zeros, step 0) where it does not exist yet. The step counters
    live on the parameters' device, as with Adam's ``capturable=True``, so that a captured CUDA graph can
    advance them.
    """
    params = list(optimizer.param_groups[0]["params"])
    for param in params:
        state = optimizer.state[param]
        if not state:
            state["step"] = th.zeros((), dtype=th.float32, device=param.device)
            state["exp_avg"] = th.zeros_like(param, memory_format=th.preserve_format)
            state["exp_avg_sq"] = th.zeros_like(param, memory_format=th.preserve_format)
        elif state["step"].device != param.device:
            state["step"] = state["step"].to(param.device, th.float32)
    states = [optimizer.state[p] for p in params]
    return params, [s["exp_avg"] for s in states], [s["exp_avg_sq"] for s in states], [s["step"] for s in states]


def hyperparameters(optimizer: th.optim.Optimizer) -> dict[str, Any]:
    """The constants of :func:`adam_step` from the optimizer's parameter group (all but the learning rate)."""
    group = optimizer.param_groups[0]
    decoupled = isinstance(optimizer, th.optim.AdamW) or group.get("decoupled_weight_decay", False)
    beta1, beta2 = group["betas"]
    return {
        "beta1": float(beta1),
        "beta2": float(beta2),
        "eps": float(group["eps"]),
        "weight_decay": float(group["weight_decay"]),
        "decoupled": bool(decoupled),
    }


def adam_step(
    state: TensorState,
    grads: list[th.Tensor] | tuple[th.Tensor, ...],
    lr: th.Tensor,
    apply: th.Tensor,
    beta1: float,
    beta2: float,
    eps: float,
    weight_decay: float,
    decoupled: bool,
) -> None:
    """
    Adam (Kingma & Ba, 2015; AdamW with ``decoupled``), in place, as ``torch.optim.Adam`` computes it:

        t <- t + 1,   m <- b1 m + (1 - b1) g,   v <- b2 v + (1 - b2) g^2,
        p <- p - lr / (1 - b1^t) * m / (sqrt(v / (1 - b2^t)) + eps)

    with ``g <- g + wd * p`` (Adam) or ``p <- p (1 - lr wd)`` (AdamW) first. Where ``apply`` is false nothing
    changes (the gradients are not even read, so NaN gradients are harmless).

    :param state: from :func:`adam_state`
    :param grads: one gradient per parameter
    :param lr: learning rate, a 0-d tensor (a schedule changes it without recompiling)
    :param apply: 0-d bool tensor
    """
    params, exp_avgs, exp_avg_sqs, steps = state
    keep = apply.to(lr.dtype)
    for param, grad, exp_avg, exp_avg_sq, step in zip(params, grads, exp_avgs, exp_avg_sqs, steps, strict=True):
        grad = th.where(apply, grad, 0.0)
        if weight_decay and decoupled:
            param.mul_(1.0 - lr * weight_decay * keep)
        elif weight_decay:
            grad = grad + weight_decay * param
        step.add_(keep)
        exp_avg.lerp_(grad, (1.0 - beta1) * keep)
        exp_avg_sq.mul_(1.0 - (1.0 - beta2) * keep).addcmul_(grad, grad, value=1.0 - beta2)
        t = step.clamp(min=1.0)  # a step skipped before the first one must not divide by 1 - b^0 = 0
        denom = (exp_avg_sq / (1.0 - beta2**t)).sqrt_().add_(eps)
        param.sub_(lr * keep / (1.0 - beta1**t) * exp_avg / denom)
