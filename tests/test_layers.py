import math

import pytest
import torch as th
from torch import nn

from sb3_stabq.networks.ensemble import EnsembleLinear, EnsembleMLP, EnsembleResidualMLP
from sb3_stabq.networks.layers import FeatureGroupNorm, group_count, make_norm, normalized_mlp


def test_group_norm_equals_torch_group_norm_without_affine():
    x = th.randn(32, 256)
    ours = make_norm("group", 256, 16)
    reference = nn.GroupNorm(16, 256, affine=False, eps=1e-5)
    assert th.allclose(ours(x), reference(x), atol=1e-5)


def test_layer_norm_equals_torch_layer_norm_without_affine():
    x = th.randn(3, 32, 64)  # (n_critics, batch, width): normalized over the features only
    reference = nn.LayerNorm(64, elementwise_affine=False, eps=1e-5)
    assert th.allclose(make_norm("layer", 64)(x), reference(x), atol=1e-5)


def test_norm_has_no_parameters():
    assert list(make_norm("group", 256).parameters()) == []


@pytest.mark.parametrize(
    ("width", "groups"),
    [(256, 16), (400, 20), (300, 15), (1024, 32), (64, 8), (32, 4), (16, 4), (12, 3), (8, 2), (7, 1), (2, 1)],
)
def test_group_rule_takes_the_divisor_nearest_the_square_root(width, groups):
    assert group_count(width) == groups
    assert width // groups >= 2
    assert make_norm("group", width).n_groups == groups


def test_explicit_group_count_is_used_or_refused_with_what_to_change():
    assert group_count(256, 16) == 16 and group_count(400, 16) == 16
    with pytest.raises(ValueError, match=r"norm_groups=16 cannot split a layer of width 100.*norm_groups=None.*10 for width"):
        FeatureGroupNorm(100, 16)
    with pytest.raises(ValueError, match=r"norm_groups=16 cannot split a layer of width 16 into groups of at least 2"):
        make_norm("group", 16, 16)  # groups of one feature: every output would be 0


@pytest.mark.parametrize("norm", ["group", "layer"])
def test_a_normalized_layer_of_one_feature_is_refused(norm):
    with pytest.raises(ValueError, match=r"width 1 would output only zeros.*=None"):
        make_norm(norm, 1)


def test_unknown_norm_is_rejected():
    with pytest.raises(ValueError, match="Unknown normalization"):
        make_norm("batch", 256)  # type: ignore[arg-type]


def _member_as_plain_network(ensemble: EnsembleMLP, member: int) -> tuple[nn.Sequential, list[nn.Linear]]:
    """Member ``member`` of the ensemble rebuilt from nn.Linear modules holding copies of its weights."""
    modules: list[nn.Module] = []
    linears: list[nn.Linear] = []
    for layer in [*ensemble.hidden, ensemble.head]:
        if isinstance(layer, EnsembleLinear):
            linear = nn.Linear(layer.in_features, layer.out_features)
            linear.weight.data.copy_(layer.weight.data[member].T)
            linear.bias.data.copy_(layer.bias.data[member, 0])
            linears.append(linear)
            modules.append(linear)
        else:
            modules.append(layer)
    return nn.Sequential(*modules), linears


@pytest.mark.parametrize("norm", ["group", "layer", None])
def test_batched_ensemble_equals_each_member_alone(norm):
    th.manual_seed(0)
    ensemble = EnsembleMLP(3, 7, [32, 32], norm, n_groups=4)
    x = th.randn(16, 7)
    q = ensemble(x)
    assert q.shape == (3, 16, 1)
    q.sum().backward()
    for member in range(3):
        plain, linears = _member_as_plain_network(ensemble, member)
        q_member = plain(x)
        assert th.allclose(q[member], q_member, atol=1e-5)
        q_member.sum().backward()
        ensemble_linears = [m for m in [*ensemble.hidden, ensemble.head] if isinstance(m, EnsembleLinear)]
        for ens_layer, linear in zip(ensemble_linears, linears, strict=True):
            assert th.allclose(ens_layer.weight.grad[member].T, linear.weight.grad, atol=1e-5)
            assert th.allclose(ens_layer.bias.grad[member, 0], linear.bias.grad, atol=1e-5)


def test_ensemble_members_start_different():
    ensemble = EnsembleMLP(2, 5, [16], "layer", 1)
    weight = ensemble.hidden[0].weight
    assert not th.allclose(weight[0], weight[1])


def _q_before_and_after_scaling_first_layer(arch: str, norm, scale: float = 3.7) -> tuple[th.Tensor, th.Tensor]:
    th.manual_seed(0)
    net = _critic(arch, norm)
    first = net.hidden[0]
    with th.no_grad():
        first.bias.normal_()  # a non-zero bias, so that it is scaled too
    x = th.randn(8, 6)
    before = net(x)
    with th.no_grad():
        first.weight.mul_(scale)
        first.bias.mul_(scale)
    return before, net(x)


@pytest.mark.parametrize("norm", ["group", "layer"])
@pytest.mark.parametrize("arch", ["mlp", "residual"])
def test_q_is_invariant_to_scaling_the_first_layer_when_normalized(norm, arch):
    before, after = _q_before_and_after_scaling_first_layer(arch, norm)
    # equal up to the eps=1e-5 inside the normalization
    assert th.allclose(before, after, atol=1e-3)


@pytest.mark.parametrize("arch", ["mlp", "residual"])
def test_q_changes_when_scaling_the_first_layer_without_normalization(arch):
    before, after = _q_before_and_after_scaling_first_layer(arch, None)
    assert (before - after).abs().max() > 0.1


def _critic(arch: str, norm):
    if arch == "mlp":
        return EnsembleMLP(2, 6, [64, 64], norm, n_groups=16)
    return EnsembleResidualMLP(2, 6, n_blocks=2, norm=norm, n_groups=16, widths=(128, 64))


def test_residual_critic_default_widths_and_shape():
    net = EnsembleResidualMLP(2, 10, n_blocks=1, norm="group", n_groups=16)
    widths = [(m.in_features, m.out_features) for m in net.modules() if isinstance(m, EnsembleLinear)]
    assert widths == [(10, 1024), (1024, 2048), (2048, 1024), (1024, 1)]
    assert net(th.randn(4, 10)).shape == (2, 4, 1)


def _assert_orthogonal(weight_out_in: th.Tensor, gain: float) -> None:
    rows, cols = weight_out_in.shape
    gram = weight_out_in @ weight_out_in.T if rows <= cols else weight_out_in.T @ weight_out_in
    assert th.allclose(gram, gain**2 * th.eye(min(rows, cols)), atol=1e-4)


def test_critic_ensemble_weights_are_orthogonal_with_gain_sqrt2_and_zero_bias():
    net = EnsembleMLP(2, 20, [64, 32], "group", 16)
    for layer in net.modules():
        if isinstance(layer, EnsembleLinear):
            for member in range(2):
                _assert_orthogonal(layer.weight[member].T, math.sqrt(2))
            assert th.count_nonzero(layer.bias) == 0


def test_normalized_mlp_weights_are_orthogonal():
    net = normalized_mlp(300, [64, 512], "layer")
    linears = [m for m in net if isinstance(m, nn.Linear)]
    assert len(linears) == 2
    for linear in linears:
        _assert_orthogonal(linear.weight, math.sqrt(2))
