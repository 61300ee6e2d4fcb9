"""The compiled update: the algorithm's own gradient step (losses, gradients, Adam, target EMA) as one graph.

``torch.compile`` traces the same Python function the eager path runs. Two settings make that one graph and
keep it equal to the eager computation:

- ``trace_autograd_ops``: Dynamo traces ``torch.autograd.grad`` into the graph instead of breaking it, so the
  backward passes are compiled and fused with the forward and the optimizer steps;
- ``fallback_random``: random numbers come from PyTorch's generator, as in eager mode, so a seeded compiled
  run draws the same noise as a seeded eager one.

Compiled graphs are cached on disk by Inductor (``TORCHINDUCTOR_CACHE_DIR``, by default under the system's
temporary folder), so the second process with the same shapes compiles in a fraction of the first's time.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, Literal, TypeVar

import torch as th

CompileUpdate = bool | Literal["auto", "cuda-graphs"]
# "auto" compiles when a learn() call trains at least this many steps (after learning_starts): compiling costs
# 17-27 s the first time here (6-7 s from the cache) and saves about 5 ms per TD2GN step (12.3 -> 7.4 ms,
# benchmarks/results/throughput.md), so a run of 50k training steps gains minutes, while tests and the demo (at
# most 15k steps) are not slowed down.
AUTO_COMPILE_MIN_STEPS = 50_000

F = TypeVar("F", bound=Callable[..., Any])


def is_compile_error(error: BaseException) -> bool:
    """Whether ``error`` is a failed compilation (Dynamo wraps the backend's errors, e.g. a missing C++ compiler or a
    damaged cache file), raised before the compiled graph ran."""
    from torch._dynamo.exc import BackendCompilerFailed

    return isinstance(error, BackendCompilerFailed)


def check_compile_update(compile_update: Any, device: th.device) -> None:
    """Reject a value of ``compile_update`` that cannot work here, saying what to use instead."""
    if not (isinstance(compile_update, bool) or compile_update in ("auto", "cuda-graphs")):
        raise ValueError(
            f"compile_update={compile_update!r}: use 'auto' (compile for long runs), True, False, or 'cuda-graphs' "
            "(compile and capture the update in a CUDA graph, device='cuda' only)."
        )
    if compile_update == "cuda-graphs" and device.type != "cuda":
        reason = "" if th.cuda.is_available() else " (torch.cuda.is_available() is False on this machine)"
        raise ValueError(
            f"compile_update='cuda-graphs' captures the update in a CUDA graph and needs device='cuda', but the model "
            f"is on {device}{reason}: use compile_update=True to compile the update on the {device.type.upper()}."
        )


def compile_gradient_step(step: F, cuda_graphs: bool) -> F:
    """
    ``step`` compiled with ``torch.compile`` (see the module docstring), with CUDA-graph capture if
    ``cuda_graphs``: then the replayed graph reads its inputs from static buffers and its outputs are copied
    before the next replay overwrites them.
    """
    options: dict[str, Any] = {"fallback_random": True}
    if cuda_graphs:
        options["triton.cudagraphs"] = True
    compiled = th.compile(step, dynamic=False, options=options)
    # PyTorch before 2.13 has no trace_autograd_ops: the graph then breaks at each torch.autograd.grad.
    settings = {"trace_autograd_ops": True} if hasattr(th._dynamo.config, "trace_autograd_ops") else {}

    @functools.wraps(step)
    def run(*args: Any, **kwargs: Any) -> Any:
        with th._dynamo.config.patch(settings):
            if cuda_graphs:
                th.compiler.cudagraph_mark_step_begin()
                return {key: value.clone() for key, value in compiled(*args, **kwargs).items()}
            return compiled(*args, **kwargs)

    return run  # type: ignore[return-value]
