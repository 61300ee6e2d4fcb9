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
import types
from collections.abc import Callable
from typing import Any, Literal, TypeVar, cast

import torch as th

CompileUpdate = bool | Literal["auto", "cuda-graphs"]
# "auto" compiles when a learn() call trains at least this many steps (after learning_starts). Measured here
# (benchmarks/results/update_levers.md, throughput.md): compiling costs about 21 s with an empty Inductor cache and
# 3-6 s from the cache, and saves about 3.5 ms per TD2GN step (eager 11.0 -> compiled 7.3-7.6 ms), so it pays for
# itself after about 6k steps cold and 1-2k warm; 20k keeps a margin of 3x, while the demo (15k steps, 14k training)
# and the tests stay eager.
AUTO_COMPILE_MIN_STEPS = 20_000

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


def _with_own_code(step: F) -> F:
    """
    ``step`` (a bound method) on a copy of its function's code object. Dynamo keeps compiled graphs and their guards
    on the code object: every model of a process would add an entry to the one cache of ``_gradient_step`` (an Optuna
    trial, a loaded model, also after they are gone), and past ``recompile_limit`` (8) the next model would train
    eagerly. With its own code, a model's graph lives and dies with it.
    """
    method = cast(types.MethodType, step)
    function = method.__func__
    own = types.FunctionType(
        function.__code__.replace(), function.__globals__, function.__name__, function.__defaults__, function.__closure__
    )
    own.__kwdefaults__ = function.__kwdefaults__
    own.__qualname__ = function.__qualname__
    return cast(F, types.MethodType(own, method.__self__))


def compile_gradient_step(step: F, cuda_graphs: bool, cpp_wrapper: bool = False) -> F:
    """
    ``step`` compiled with ``torch.compile`` (see the module docstring), with CUDA-graph capture if
    ``cuda_graphs``: then the replayed graph reads its inputs from static buffers and its outputs are copied
    before the next replay overwrites them. ``cpp_wrapper``: the code that calls the graph's kernels is C++
    instead of Python (for a CPU model: 4-7% faster per update and no slower to compile, measured by
    ``benchmarks/measure/update_levers.py``).
    """
    step = _with_own_code(step)
    options: dict[str, Any] = {"fallback_random": True}
    if cuda_graphs:
        options["triton.cudagraphs"] = True
    if cpp_wrapper:
        options["cpp_wrapper"] = True
    compiled = th.compile(step, dynamic=False, options=options)
    # PyTorch before 2.13 has no trace_autograd_ops: the graph then breaks at each torch.autograd.grad.
    settings = {"trace_autograd_ops": True} if hasattr(th._dynamo.config, "trace_autograd_ops") else {}
    # One patch object for every call: each new one creates a ContextVar that the thread's context keeps for good
    # (0.2-0.6 KB per gradient step, about 0.2 GB over a 1M-step run).
    dynamo_settings = th._dynamo.config.patch(settings)

    @functools.wraps(step)
    def run(*args: Any, **kwargs: Any) -> Any:
        with dynamo_settings:
            if cuda_graphs:
                th.compiler.cudagraph_mark_step_begin()
                return {key: value.clone() for key, value in compiled(*args, **kwargs).items()}
            return compiled(*args, **kwargs)

    return run  # type: ignore[return-value]
