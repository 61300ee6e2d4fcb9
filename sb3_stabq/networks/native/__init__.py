"""A native GroupNorm kernel for the thesis' critic layer (width 256, 16 groups of 16 features) on AVX-512 CPUs, and
the build of the package's native operators (this kernel's and the oneDNN products of ``onednn_linear.cpp``,
:mod:`sb3_stabq.networks.matmul`).

``group_norm16.cpp`` computes the forward and backward of GroupNorm without affine (its header gives the formulas)
and registers them as the operators ``sb3_stabq::group_norm16`` and ``sb3_stabq::group_norm16_backward``. This
module builds it once with ``torch.utils.cpp_extension`` (cached in ``TORCH_EXTENSIONS_DIR``, by default
``~/.cache/torch_extensions``; about 30 s the first time, milliseconds after), and registers its gradient and its
output shapes for ``torch.compile``. The eager update calls it; the compiled update keeps Inductor's own fused
GroupNorm, which was as fast inside the graph (see ``IN_COMPILED_UPDATE``).

Where it cannot be used (no C++ compiler or ninja, a CPU without AVX-512, ``SB3_STABQ_NATIVE=0``, another dtype or
device), ``FeatureGroupNorm`` computes the same formula with ``F.layer_norm``.
"""

from __future__ import annotations

import functools
import os
import platform
import shutil
import time
import warnings
from pathlib import Path
from typing import Any

import torch as th

GROUP_SIZE = 16  # features per group
BLOCK = 256  # features per kernel block: 16 groups of 16
SOURCE = Path(__file__).with_name("group_norm16.cpp")
# Whether the compiled update calls the kernel too. It does not: with it, the compiled update was no faster (1.003x
# the time, benchmarks/results/update_levers.md; Inductor fuses less around an opaque call), while the eager update
# is 12% faster with it.
IN_COMPILED_UPDATE = False
# A build takes about 30 s. torch's build lock (a file in the build folder) outlives a process killed while it
# builds, and every later process would wait for it without end; one older than this is taken as left over.
STALE_LOCK_S = 300.0


@functools.cache
def _cpuinfo(field: str) -> str:
    """The value of ``field`` for the first CPU in ``/proc/cpuinfo`` (empty where it cannot be read)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return ""
    return next((line.split(":", 1)[1].strip() for line in lines if line.split(":", 1)[0].strip() == field), "")


def cpu_flags() -> frozenset[str]:
    """The flags of the first CPU in ``/proc/cpuinfo`` (empty where it cannot be read); the benchmark records name
    those that pick kernels (``sb3_stabq.bench.runner.KERNEL_CPU_FLAGS``)."""
    return frozenset(_cpuinfo("flags").split())


def cpu_vendor() -> str:
    """The ``vendor_id`` of the first CPU (``GenuineIntel``, ``AuthenticAMD``; empty where it cannot be read)."""
    return _cpuinfo("vendor_id")


def _cpu_has_avx512() -> bool:
    return "avx512f" in cpu_flags()


def build(name: str, source: Path, extra_cflags: list[str], failure: str) -> bool:
    """
    Build and load the operators of ``source`` as the extension ``name`` (once: later processes load the cached
    build); where the build fails (no C++ compiler or ninja), warn with ``failure`` (what runs instead) and return
    False.
    """
    from torch.utils.cpp_extension import _get_build_directory, load

    if shutil.which("ninja") is None:  # the ninja wheel's binary, where the environment's bin folder is not on PATH
        try:
            import ninja

            os.environ["PATH"] = ninja.BIN_DIR + os.pathsep + os.environ.get("PATH", "")
        except ImportError:
            pass
    clear_stale_lock(Path(_get_build_directory(name, verbose=False)) / "lock")
    try:
        load(name, [str(source)], extra_cflags=extra_cflags, is_python_module=False)
    except Exception as error:  # no compiler, no ninja, a failed build
        warnings.warn(
            f"sb3_stabq: {source.name} could not be built ({type(error).__name__}: {str(error)[-500:]}); {failure}",
            RuntimeWarning,
            stacklevel=3,
        )
        return False
    return True


@functools.cache
def available() -> bool:
    """Whether the kernel is built and loaded here (built at the first call; a failed build warns once)."""
    if os.environ.get("SB3_STABQ_NATIVE", "1") == "0" or platform.machine() != "x86_64" or not _cpu_has_avx512():
        return False
    failure = "GroupNorm runs through torch instead (the same numbers, slower). SB3_STABQ_NATIVE=0 skips the attempt."
    if not build("sb3_stabq_group_norm16", SOURCE, ["-O3", "-mavx512f"], failure):
        return False
    th.library.register_fake("sb3_stabq::group_norm16", _fake_forward)
    th.library.register_fake("sb3_stabq::group_norm16_backward", _fake_backward)
    th.library.register_autograd("sb3_stabq::group_norm16", _backward, setup_context=_save_outputs)
    return True


def clear_stale_lock(lock: Path, max_age_s: float = STALE_LOCK_S, poll_s: float = 1.0) -> None:
    """Wait while another process builds the kernel (``lock`` exists), and remove a lock older than ``max_age_s``:
    the leftover of a build whose process was killed, which torch's ``load`` would wait for forever."""
    while True:
        try:
            age = time.time() - lock.stat().st_mtime
        except FileNotFoundError:
            return
        if age > max_age_s:
            lock.unlink(missing_ok=True)
            warnings.warn(
                f"sb3_stabq: removed {lock}, {age:.0f} s old: left by a build of a native kernel that did not finish "
                "(its process was killed); building again.",
                RuntimeWarning,
                stacklevel=4,
            )
            return
        time.sleep(poll_s)


def applies(width: int, n_groups: int) -> bool:
    """Whether a GroupNorm over ``width`` features in ``n_groups`` groups can run the kernel here."""
    return width % BLOCK == 0 and width == GROUP_SIZE * n_groups and available()


def runs_here(x: th.Tensor) -> bool:
    """Whether ``x`` (the input of a GroupNorm that :func:`applies`) goes through the kernel: float32 on the CPU, and
    an eager computation unless ``IN_COMPILED_UPDATE``."""
    return x.dtype == th.float32 and x.device.type == "cpu" and (IN_COMPILED_UPDATE or not th.compiler.is_compiling())


def group_norm16(x: th.Tensor, eps: float) -> th.Tensor:
    """GroupNorm without affine over the last dimension of a float32 CPU tensor, in groups of 16 features."""
    return th.ops.sb3_stabq.group_norm16(x, eps)[0]


def _fake_forward(x: th.Tensor, eps: float) -> tuple[th.Tensor, th.Tensor]:
    return th.empty_like(x, memory_format=th.contiguous_format), x.new_empty((*x.shape[:-1], x.shape[-1] // GROUP_SIZE))


def _fake_backward(grad: th.Tensor, y: th.Tensor, rstd: th.Tensor) -> th.Tensor:
    return th.empty_like(y)


def _save_outputs(ctx: Any, inputs: tuple, output: tuple[th.Tensor, th.Tensor]) -> None:
    ctx.save_for_backward(*output)


def _backward(ctx: Any, grad_y: th.Tensor, grad_rstd: th.Tensor | None) -> tuple[th.Tensor, None]:
    y, rstd = ctx.saved_tensors
    return th.ops.sb3_stabq.group_norm16_backward(grad_y, y, rstd), None
