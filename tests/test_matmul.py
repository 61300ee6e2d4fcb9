import pytest
import torch as th
import torch.nn.functional as F

from sb3_stabq.networks import matmul, native
from sb3_stabq.networks.ensemble import EnsembleLinear
from sb3_stabq.networks.layers import Linear

needs_onednn = pytest.mark.skipif(
    not matmul.build_operators(), reason="the oneDNN operators need x86-64, a PyTorch with oneDNN and a C++ compiler"
)


def _set_onednn(monkeypatch, value):
    """``SB3_STABQ_ONEDNN=value`` as if set before the process started (``available`` is read once per process)."""
    monkeypatch.setenv("SB3_STABQ_ONEDNN", value)
    matmul.available.cache_clear()


@pytest.fixture
def onednn_on(monkeypatch):
    """The layers through oneDNN, also on an Intel CPU (where they default to MKL)."""
    _set_onednn(monkeypatch, "1")
    yield
    monkeypatch.undo()
    matmul.available.cache_clear()


@pytest.fixture
def onednn_off(monkeypatch):
    _set_onednn(monkeypatch, "0")
    yield
    monkeypatch.undo()
    matmul.available.cache_clear()


def _inputs(batch=33, n_in=17, n_out=9, seed=0):
    generator = th.Generator().manual_seed(seed)
    x = th.randn(batch, n_in, generator=generator, requires_grad=True)
    weight = th.randn(n_out, n_in, generator=generator, requires_grad=True)
    bias = th.randn(n_out, generator=generator, requires_grad=True)
    return x, weight, bias


def _value_and_grads(fn, x, weight, bias):
    out = fn(x, weight, bias)
    # A loss whose gradient differs per output element, so that a transposed or summed-over-the-wrong-axis gradient fails.
    loss = (out * th.linspace(-1.0, 2.0, out.numel()).reshape(out.shape)).sum()
    return (out, *th.autograd.grad(loss, (x, weight, bias)))


@needs_onednn
def test_onednn_linear_and_its_gradients_equal_f_linear():
    x, weight, bias = _inputs()
    ours = _value_and_grads(matmul.linear, x, weight, bias)
    reference = _value_and_grads(F.linear, x, weight, bias)
    for name, a, b in zip(("output", "grad_x", "grad_weight", "grad_bias"), ours, reference, strict=True):
        assert th.allclose(a, b, rtol=1e-5, atol=1e-5), name


@needs_onednn
def test_onednn_linear_takes_transposed_weights_and_no_bias():
    x, weight, _ = _inputs()
    weight_t = weight.detach().t().contiguous().requires_grad_()  # (in, out): .t() is a strided (out, in) view
    out = matmul.linear(x, weight_t.t(), None)
    assert th.allclose(out, x @ weight_t, rtol=1e-5, atol=1e-5)
    (grad,) = th.autograd.grad(out.sum(), weight_t)
    assert th.allclose(grad, x.detach().t() @ th.ones_like(out), rtol=1e-5, atol=1e-5)


@needs_onednn
def test_the_operators_pass_the_custom_operator_checks():
    """Fake (meta) shapes, the autograd registration and the schema, as torch.compile relies on them."""
    x, weight, bias = _inputs(batch=5, n_in=4, n_out=3)
    ops = th.ops.sb3_stabq
    th.library.opcheck(ops.onednn_linear.default, (x, weight, bias))
    th.library.opcheck(ops.onednn_linear.default, (x, weight, None))
    members_weight = th.randn(2, 4, 3, requires_grad=True)
    members_bias = th.randn(2, 1, 3, requires_grad=True)
    th.library.opcheck(ops.onednn_ensemble_linear.default, (x, members_weight, members_bias))
    th.library.opcheck(ops.onednn_ensemble_linear.default, (th.randn(2, 5, 4), members_weight, members_bias))
    grad = th.randn(2, 5, 3)
    th.library.opcheck(ops.onednn_ensemble_linear_backward_input.default, (grad, members_weight.detach(), True))
    th.library.opcheck(ops.onednn_ensemble_linear_backward_weight.default, (grad, x.detach()))


@needs_onednn
@pytest.mark.parametrize("shared_input", [True, False])
def test_ensemble_through_onednn_and_its_gradients_equal_the_batched_product(shared_input, onednn_on):
    layer = EnsembleLinear(n_members=3, in_features=6, out_features=4)
    assert layer.onednn
    x = (th.randn(7, 6) if shared_input else th.randn(3, 7, 6)).requires_grad_()
    assert matmul.runs_here(x)
    parameters = (x, layer.weight, layer.bias)
    ours = _value_and_grads(lambda x, weight, bias: layer(x), *parameters)
    reference = _value_and_grads(lambda x, weight, bias: th.baddbmm(bias, x.expand(3, 7, 6), weight), *parameters)
    assert ours[0].shape == (3, 7, 4)
    for name, a, b in zip(("output", "grad_x", "grad_weight", "grad_bias"), ours, reference, strict=True):
        assert a.shape == b.shape and th.allclose(a, b, rtol=1e-5, atol=1e-5), name


def test_bf16_autocast_and_other_dtypes_use_the_torch_product():
    layer = Linear(6, 4)
    x = th.randn(5, 6)
    with th.autocast("cpu", dtype=th.bfloat16):
        assert not matmul.runs_here(x)
        assert layer(x).dtype == th.bfloat16  # F.linear under autocast; the oneDNN path would return float32
    assert not matmul.runs_here(x.double())
    assert th.equal(layer.double()(x.double()), F.linear(x.double(), layer.weight, layer.bias))


@needs_onednn
@pytest.mark.parametrize(
    ("vendor", "setting", "expected"),
    [("AuthenticAMD", None, True), ("GenuineIntel", None, False), ("GenuineIntel", "1", True), ("AuthenticAMD", "0", False)],
)
def test_by_default_only_a_cpu_not_made_by_intel_multiplies_through_onednn(monkeypatch, vendor, setting, expected):
    monkeypatch.setattr(native, "cpu_vendor", lambda: vendor)
    if setting is None:
        monkeypatch.delenv("SB3_STABQ_ONEDNN", raising=False)
    else:
        monkeypatch.setenv("SB3_STABQ_ONEDNN", setting)
    matmul.available.cache_clear()
    try:
        assert matmul.available() is expected
        assert Linear(3, 2).onednn is expected and EnsembleLinear(2, 3, 2).onednn is expected
    finally:
        monkeypatch.undo()
        matmul.available.cache_clear()


def test_environment_variable_turns_onednn_off(onednn_off):
    layer = Linear(6, 4)
    x = th.randn(5, 6)
    assert not matmul.available() and not layer.onednn
    assert th.equal(layer(x), F.linear(x, layer.weight, layer.bias))
