"""``precision="bf16"``: the same gradient step under bfloat16 autocast, within a stated tolerance of float32's on a
fixed batch, compiled and eager alike, and kept by save/load (``sb3_stabq.update.precision``)."""

import copy
import warnings

import pytest
import torch as th

from sb3_stabq import AQL, TD2GN, SACLite
from sb3_stabq.update.precision import autocast, native_bf16, uses_bf16

CPU = th.device("cpu")
SMALL = {"net_arch": [64, 64]}
# bfloat16 keeps 8 bits of mantissa: each matrix product's inputs are rounded by up to 2^-9 (0.2%); a loss is then
# within 2% of its fp32 value, or 0.01 where it is near zero (the actor's loss -Q is about 0.2 here)
LOSS_TOLERANCE, LOSS_ABS_TOLERANCE = 0.02, 0.01


def _filled(algo, policy_kwargs=None, policy="MlpPolicy", **kwargs):
    """A model whose buffer holds 300 random steps of Pendulum-v1, and one fixed batch of them."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # bf16 emulated on a CPU without it
        policy_kwargs = {**SMALL, **(policy_kwargs or {})}
        model = algo(policy, "Pendulum-v1", learning_starts=300, seed=0, policy_kwargs=policy_kwargs, **kwargs)
    model.learn(300)
    return model, model.replay_buffer.sample(128)


def _one_step(model, data, bf16):
    model = copy.deepcopy(model)
    model._bf16 = bf16
    model.policy.set_training_mode(True)
    step = model._gradient_step_function()
    th.manual_seed(0)  # the same target-policy and actor noise in every variant
    with autocast(model.device, bf16):
        outputs = step(data, th.tensor(1e-3))
    return model, {key: float(value) for key, value in outputs.items()}


def test_an_unknown_precision_says_what_to_pass():
    with pytest.raises(ValueError, match=r"use 'fp32' .* 'bf16' .* or 'auto'"):
        TD2GN("MlpPolicy", "Pendulum-v1", precision="fp16")


def test_auto_takes_bf16_only_where_the_hardware_has_it_and_bf16_warns_where_it_is_emulated():
    assert uses_bf16("auto", CPU) == native_bf16(CPU) and not uses_bf16("fp32", CPU)
    if not native_bf16(CPU):
        with pytest.warns(RuntimeWarning, match="emulated"):
            assert uses_bf16("bf16", CPU)


@pytest.mark.parametrize(
    ("algo", "kwargs"), [(TD2GN, {}), (AQL, {"asymmetry": 0.6}), (SACLite, {})], ids=["td2gn", "aql", "saclite"]
)
def test_the_bf16_update_is_within_tolerance_of_fp32_on_a_fixed_batch(algo, kwargs):
    model, data = _filled(algo, **kwargs)
    fp32_model, fp32 = _one_step(model, data, bf16=False)
    bf16_model, bf16 = _one_step(model, data, bf16=True)
    for key in ("critic_loss", "actor_loss"):
        assert bf16[key] == pytest.approx(fp32[key], rel=LOSS_TOLERANCE, abs=LOSS_ABS_TOLERANCE), key
    # The weights stay float32, and the step moved them the same way. Adam's first step is -lr * sign(gradient),
    # which turns the rounding of a gradient's smallest entries into whole steps (a GroupNorm actor's first layer:
    # cosine 0.875 of the steps where the gradients' is 0.999); SGD moves each weight by the gradient itself.
    model, data = _filled(algo, policy_kwargs={"optimizer_class": th.optim.SGD}, **kwargs)
    (fp32_model, _), (bf16_model, _) = (_one_step(model, data, bf16=bf16) for bf16 in (False, True))
    before = dict(model.policy.named_parameters())
    for name, weight in bf16_model.policy.named_parameters():
        assert weight.dtype == th.float32
        reference = dict(fp32_model.policy.named_parameters())[name] - before[name]
        moved = weight - before[name]
        if reference.norm() > 0:
            assert th.nn.functional.cosine_similarity(moved.flatten(), reference.flatten(), dim=0) > 0.9, name


def test_a_saturated_actor_keeps_its_gradient_under_bf16():
    # In bfloat16, tanh(4) rounds to exactly 1, where its gradient is 0: with the actor's output layer in bf16 a
    # saturated actor received no gradient and stayed at the bounds (benchmarks/results/bf16_1e5, Pendulum-v1). The
    # output layers run in float32 (sb3_stabq.networks.layers.float32_output).
    model, data = _filled(TD2GN)
    with th.no_grad():
        model.actor.mu.bias.fill_(4.0)
        model.actor.mu.weight.zero_()
    with autocast(CPU, True):
        actions = model.actor(data.observations)
    actions.sum().backward()
    assert (model.actor.mu.bias.grad > 0).all()
    assert actions.dtype == th.float32 and (actions < 1.0).all()


@pytest.mark.parametrize("policy", ["MlpPolicy", "CNFPolicy", "VQLPolicy"])
def test_every_output_leaves_bf16_autocast_in_float32(policy):
    # Q-values, actions and log-densities: bf16 would round Q of about 300 to steps of 2, and tanh and the
    # densities' logs lose their tails
    model, data = _filled(SACLite, policy=policy)
    with th.no_grad(), autocast(CPU, True):
        actions, log_prob = model.actor.action_log_prob(data.observations)
        q_values = model.critic(data.observations, actions)
    assert actions.dtype == log_prob.dtype == q_values.dtype == th.float32


@pytest.mark.compile
def test_compiled_and_eager_bf16_updates_agree():
    model, data = _filled(TD2GN, compile_update=True)
    _, compiled = _one_step(model, data, bf16=True)
    eager_model = copy.deepcopy(model)
    eager_model._use_compiled = False
    _, eager = _one_step(eager_model, data, bf16=True)
    for key in ("critic_loss", "actor_loss"):
        assert compiled[key] == pytest.approx(eager[key], rel=LOSS_TOLERANCE, abs=LOSS_ABS_TOLERANCE), key


def test_save_and_load_keep_the_precision(tmp_path):
    model, _ = _filled(TD2GN, precision="bf16")
    model.save(tmp_path / "model.zip")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        loaded = TD2GN.load(tmp_path / "model.zip")
    assert loaded.precision == "bf16" and loaded._bf16
    assert TD2GN.load(tmp_path / "model.zip", precision="fp32")._bf16 is False
