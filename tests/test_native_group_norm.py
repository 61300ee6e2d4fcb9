"""The native GroupNorm kernel (width 256, groups of 16; sb3_stabq.networks.native) computes what nn.GroupNorm computes,
forward and backward, and the torch formulation takes over where the kernel does not apply."""

import os
import platform
import threading
import time

import pytest
import torch as th
from torch import nn

from sb3_stabq.networks import native
from sb3_stabq.networks.layers import FeatureGroupNorm

needs_kernel = pytest.mark.skipif(not native.available(), reason="the native kernel needs an AVX-512 CPU and a compiler")


def test_the_kernel_builds_on_an_avx512_machine_with_a_compiler():
    if platform.machine() != "x86_64" or not native._cpu_has_avx512():
        pytest.skip("not an AVX-512 x86 machine")
    assert native.available(), "the kernel failed to build here (see the RuntimeWarning)"
    assert FeatureGroupNorm(256, None).native and FeatureGroupNorm(512, 32).native
    assert not FeatureGroupNorm(64, None).native and not FeatureGroupNorm(256, 8).native  # other group sizes


@needs_kernel
@pytest.mark.parametrize("shape", [(300, 256), (2, 64, 256), (3, 512)])
def test_kernel_forward_and_backward_equal_torch_group_norm(shape):
    width = shape[-1]
    x = (th.randn(shape) * 4 + th.linspace(-3, 3, width)).requires_grad_(True)  # groups with different means
    x_ref = x.detach().reshape(-1, width).requires_grad_(True)
    layer = FeatureGroupNorm(width, width // 16)
    assert layer.native
    y = layer(x)
    y_ref = nn.GroupNorm(width // 16, width, affine=False, eps=1e-5)(x_ref)
    assert th.allclose(y.reshape(-1, width), y_ref, atol=2e-6)
    upstream = th.randn(shape)
    (grad,) = th.autograd.grad(y, x, upstream)
    (grad_ref,) = th.autograd.grad(y_ref, x_ref, upstream.reshape(-1, width))
    assert th.allclose(grad.reshape(-1, width), grad_ref, atol=2e-6)


@needs_kernel
def test_kernel_and_torch_formulation_agree_and_other_inputs_use_torch():
    layer = FeatureGroupNorm(256, None)
    x = th.randn(8, 256) * 2 + 1
    native_y = layer(x)
    layer.native = False
    assert th.allclose(native_y, layer(x), atol=2e-6)
    layer.native = True
    assert not native.runs_here(x.double()) and native.runs_here(x)
    assert th.allclose(layer(x.double()), nn.GroupNorm(16, 256, affine=False, eps=1e-5)(x.double()), atol=1e-10)


@needs_kernel
def test_the_compiled_update_keeps_inductors_group_norm():
    layer = FeatureGroupNorm(256, None)
    x = th.randn(8, 256)
    graphs = []

    def backend(graph, example_inputs):
        graphs.append(graph)
        return graph.forward

    th.compile(layer, backend=backend)(x)
    assert graphs and not any("group_norm16" in str(node.target) for node in graphs[0].graph.nodes)


def test_a_build_lock_left_by_a_killed_process_is_removed_and_a_live_one_waited_for(tmp_path):
    # torch's load() waits for its build lock without end: a process killed while building (a Ctrl-C, a killed test
    # run) left one, and every later TD2GN process hung at "Using cpu device"
    lock = tmp_path / "lock"
    lock.touch()
    old = time.time() - native.STALE_LOCK_S - 1
    os.utime(lock, (old, old))
    with pytest.warns(RuntimeWarning, match="did not finish"):
        native.clear_stale_lock(lock)
    assert not lock.exists()
    lock.touch()  # a build in progress: waited for until its process releases the lock
    release = threading.Timer(0.3, lock.unlink)
    release.start()
    start = time.monotonic()
    native.clear_stale_lock(lock, poll_s=0.05)
    assert not lock.exists() and time.monotonic() - start >= 0.25
