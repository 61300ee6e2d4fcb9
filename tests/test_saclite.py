import copy
import functools
import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from envs import ReachTargetEnv

from sb3_stabq import SACLite, SACLiteThesis
from sb3_stabq.networks.layers import FeatureGroupNorm
from sb3_stabq.saclite.policies import CNFActor, SquashedGaussianActor, VQLActor

SMALL = dict(learning_starts=50, batch_size=32, buffer_size=2_000, learning_rate=1e-3)


@functools.cache
def _trained_once(policy: str, action_dim: int, steps: int) -> SACLite:
    """A model trained once per session and shared by the read-only tests below."""
    return _trained(policy, action_dim, steps)


def _trained(policy: str, action_dim: int, steps: int = 0, **kwargs) -> SACLite:
    model = SACLite(policy, ReachTargetEnv(action_dim), seed=0, **SMALL, **kwargs)
    if steps:
        model.learn(steps)
    return model


def _float64(actor):
    """The actor in float64 (SB3's preprocessing casts observations to float32; these are flat Box observations)."""
    actor = actor.double()
    actor.features = lambda obs: obs
    return actor


def _obs(n: int = 3) -> th.Tensor:
    return th.tensor(np.random.default_rng(1).uniform(-1, 1, (n, 3)), dtype=th.float64)


def _integral_of_density(actor, obs: th.Tensor, action_dim: int) -> float:
    """
    Integral of exp(log_prob(obs, a)) over [-1, 1]^d, by the trapezoid rule on a = tanh(u), u in [-10, 10]^d
    (da = (1 - tanh(u)^2) du), in float64.
    """
    points = 20_001 if action_dim == 1 else 401
    u = th.linspace(-10.0, 10.0, points, dtype=th.float64)
    grid = th.cartesian_prod(*([u] * action_dim)).reshape(-1, action_dim)
    actions = th.tanh(grid)
    jacobian = (1.0 - actions.square()).prod(dim=-1)
    with th.no_grad():
        density = th.exp(actor.log_prob(obs.expand(len(grid), -1), actions)) * jacobian
    density = density.reshape([points] * action_dim)
    for _ in range(action_dim):
        density = th.trapezoid(density, u, dim=0)
    return float(density)


def _has_group_norm(module: th.nn.Module) -> bool:
    return any(isinstance(m, FeatureGroupNorm) for m in module.modules())


@pytest.mark.parametrize("policy", ["MlpPolicy", "CNFPolicy", "VQLPolicy"])
def test_defaults_are_the_thesis_configuration_with_td2gns_levers(policy):
    model = SACLite(policy, "Pendulum-v1")
    assert (model.learning_rate, model.batch_size, model.buffer_size, model.learning_starts) == (1e-3, 256, 1_000_000, 10_000)
    assert (model.gamma, model.tau, model.ent_coef, model.target_entropy) == (0.99, 0.02, "auto", -1.0)
    assert model.policy_kwargs == {} and model.policy_defaults == {"actor_norm": "group"}
    assert model.actor.actor_norm == "group" and _has_group_norm(model.actor) and _has_group_norm(model.critic)
    assert model.ent_coef_optimizer.param_groups[0]["lr"] == 1e-3
    # the thesis' configuration (section 3.2), one name away
    thesis = SACLiteThesis(policy, "Pendulum-v1")
    assert (thesis.learning_rate, thesis.tau, thesis.policy_defaults) == (3e-4, 0.005, {"actor_norm": None})
    assert not _has_group_norm(thesis.actor) and _has_group_norm(thesis.critic)
    given = SACLite(policy, "Pendulum-v1", policy_kwargs=dict(actor_norm=None))
    assert not _has_group_norm(given.actor)


def test_a_model_saved_before_the_defaults_changed_loads_as_it_was_built(tmp_path):
    # Such a file has no policy_defaults: its actor had the policy's own default (None), not a GroupNorm.
    old = SACLiteThesis("MlpPolicy", ReachTargetEnv(2), seed=0, **SMALL)
    del old.policy_defaults
    old.save(tmp_path / "old")
    obs = np.random.default_rng(0).uniform(-1, 1, (16, 3)).astype(np.float32)
    for cls in (SACLite, SACLiteThesis):
        loaded = cls.load(tmp_path / "old")
        assert not _has_group_norm(loaded.actor)
        np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], old.predict(obs, deterministic=True)[0])
    new = SACLite("MlpPolicy", ReachTargetEnv(2), seed=0, **SMALL)
    new.save(tmp_path / "new")
    loaded = SACLiteThesis.load(tmp_path / "new")  # one algorithm: either class loads either file
    assert _has_group_norm(loaded.actor)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], new.predict(obs, deterministic=True)[0])


@pytest.mark.parametrize("policy", ["MlpPolicy", "CNFPolicy"])
@pytest.mark.parametrize("action_dim", [1, 2])
@pytest.mark.parametrize("steps", [0, 400], ids=["init", "trained"])
def test_density_integrates_to_one(policy, action_dim, steps):
    actor = _float64(copy.deepcopy(_trained_once(policy, action_dim, steps).actor))
    integrals = [_integral_of_density(actor, obs[None], action_dim) for obs in _obs()]
    print(f"{policy} d={action_dim} after {steps} steps: integrals {[round(value, 5) for value in integrals]}")
    assert integrals == pytest.approx([1.0] * len(integrals), abs=0.02)


def test_trained_flow_is_not_a_plain_gaussian():
    """The CNF check above is only meaningful if the couplings actually transform the latent."""
    actor = _float64(copy.deepcopy(_trained_once("CNFPolicy", 2, 400).actor))
    z0 = th.zeros(1, 2, dtype=th.float64)
    context = actor.latent(actor.features(_obs(1)))
    z, log_det = actor.flow(z0, context)
    assert log_det.abs().item() > 1e-3
    assert not th.allclose(z, z0, atol=1e-3)


@pytest.mark.parametrize("policy", ["MlpPolicy", "CNFPolicy"])
@pytest.mark.parametrize("action_dim", [1, 2])
def test_sampled_log_prob_equals_log_prob_of_the_sample(policy, action_dim):
    actor = _float64(_trained(policy, action_dim, 200).actor)
    obs = _obs(64)
    with th.no_grad():
        actions, log_prob = actor.action_log_prob(obs)
        assert actions.shape == (64, action_dim) and log_prob.shape == (64,)
        assert (actions.abs() <= 1).all()
        assert th.allclose(actor.log_prob(obs, actions), log_prob, atol=1e-6)


def test_deterministic_actions_are_the_mode_like_actions():
    gaussian = _trained("MlpPolicy", 2).actor
    flow = _trained("CNFPolicy", 2).actor
    vql = _trained("VQLPolicy", 2).actor
    assert isinstance(gaussian, SquashedGaussianActor) and isinstance(flow, CNFActor) and isinstance(vql, VQLActor)
    obs = _obs(5).float()
    with th.no_grad():
        latent = gaussian.latent(gaussian.features(obs))
        assert th.allclose(gaussian(obs, deterministic=True), th.tanh(gaussian.head(latent)[0]))
        latent = flow.latent(flow.features(obs))
        assert th.allclose(flow(obs, deterministic=True), th.tanh(flow.flow(flow.head(latent)[0], latent)[0]))
        assert th.equal(vql(obs, deterministic=True), vql(obs, deterministic=True))
        assert not th.equal(vql(obs), vql(obs))


@pytest.mark.parametrize("steps", [0, 300], ids=["init", "trained"])
def test_vql_entropy_estimate_is_a_lower_bound_of_the_true_entropy(steps):
    model = _trained("VQLPolicy", 1, steps, policy_kwargs=dict(actor_kwargs=dict(latent_dim=1)))
    actor = _float64(model.actor)
    obs = _obs(1)
    with th.no_grad():
        latent = actor.latent(actor.features(obs))
        z_mean, z_log_std = actor.latent_head(latent)
        z_std = z_log_std.exp().item()
        # true density of u = atanh(a): p(u) = int N(u; m(z), s(z)) N(z; mu, sigma) dz, on grids over z and u
        z = th.linspace(z_mean.item() - 10 * z_std, z_mean.item() + 10 * z_std, 4001, dtype=th.float64)[:, None]
        a_mean, a_log_std = actor._action_gaussian(latent.expand(len(z), -1), z)
        p_z = th.exp(-0.5 * ((z[:, 0] - z_mean[0, 0]) / z_std) ** 2) / (z_std * math.sqrt(2 * math.pi))
        u = th.linspace(-15, 15, 6001, dtype=th.float64)
        a_std = a_log_std.exp()
        p_u_given_z = th.exp(-0.5 * ((u[None, :] - a_mean) / a_std) ** 2) / (a_std * math.sqrt(2 * math.pi))
        p_u = th.trapezoid(p_u_given_z * p_z[:, None], z[:, 0], dim=0)
        assert th.trapezoid(p_u, u).item() == pytest.approx(1.0, abs=1e-3)
        # entropy of a = tanh(u): H(a) = -int p(u) [log p(u) - log(1 - tanh(u)^2)] du
        log_p_a = th.log(p_u.clamp_min(1e-300)) - th.log1p(-th.tanh(u).square()).clamp_min(-700)
        true_entropy = -th.trapezoid(p_u * log_p_a, u).item()
        # the training estimate, by Monte Carlo
        _, log_prob = actor.action_log_prob(obs.expand(200_000, -1))
        estimate, standard_error = -log_prob.mean().item(), log_prob.std().item() / math.sqrt(200_000)
    assert estimate <= true_entropy + 3 * standard_error
    # the gap is KL(pi(z|a,s) || q(z|a,s)) >= 0; report it
    print(f"VQL entropy: true {true_entropy:.4f}, training estimate {estimate:.4f}")


def test_vql_inference_network_is_trained():
    model = _trained("VQLPolicy", 2)
    before = [p.clone() for p in model.actor.inference_net.parameters()]
    model.learn(150)
    assert any(not th.equal(b, p) for b, p in zip(before, model.actor.inference_net.parameters(), strict=True))


def test_auto_entropy_coefficient_is_tuned_and_fixed_one_is_not():
    auto = _trained("MlpPolicy", 1, 200, ent_coef="auto_0.1")
    assert auto.log_ent_coef is not None
    assert auto.log_ent_coef.exp().item() != pytest.approx(0.1)
    assert auto.target_entropy == -1.0
    fixed = _trained("MlpPolicy", 2, 200, ent_coef=1e-7)
    assert fixed.log_ent_coef is None and fixed.logger.name_to_value["train/ent_coef"] == pytest.approx(1e-7)
    assert "train/log_prob_per_dim" in fixed.logger.name_to_value


def test_target_entropy_can_be_set():
    assert _trained("MlpPolicy", 2, target_entropy=-0.5).target_entropy == -0.5


@pytest.mark.parametrize("ent_coef", ["automatic", "auto_-1", -0.1])
def test_bad_entropy_coefficient_is_rejected(ent_coef):
    with pytest.raises(ValueError, match="ent_coef"):
        SACLite("MlpPolicy", ReachTargetEnv(1), ent_coef=ent_coef)


def test_no_entropy_term_in_the_td_target(monkeypatch):
    """With a huge fixed beta the TD target must still be r + gamma * min_i Q_i(s', a') (no -beta log pi term)."""
    from sb3_stabq.update import off_policy

    model = _trained("MlpPolicy", 1, 60, ent_coef=1e6, tau=1.0)
    data = model.replay_buffer.sample(16)
    next_actions, _ = model.actor.action_log_prob(data.next_observations)
    next_actions = next_actions.detach()
    with th.no_grad():
        expected = data.rewards + (1 - data.dones) * model.gamma * model.critic(data.next_observations, next_actions).amin(0)
    targets = []

    def spy(*args):
        targets.append(off_policy.ensemble_min_td_target.__wrapped__(*args))
        return targets[-1]

    spy.__wrapped__ = off_policy.ensemble_min_td_target  # type: ignore[attr-defined]
    monkeypatch.setattr(off_policy, "ensemble_min_td_target", spy)
    model._critic_step(data, next_actions, th.tensor(model.lr_schedule(1)))
    assert len(targets) == 1 and th.allclose(targets[0], expected, atol=1e-5)


@pytest.mark.parametrize("policy", ["MlpPolicy", "CNFPolicy", "VQLPolicy"])
def test_save_load_keeps_deterministic_actions(policy, tmp_path):
    model = _trained(policy, 2, 120, ent_coef="auto")
    obs = np.random.default_rng(0).uniform(-1, 1, (16, 3)).astype(np.float32)
    actions, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model")
    loaded = SACLite.load(tmp_path / "model")
    assert type(loaded.actor) is type(model.actor)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], actions)
    assert loaded.log_ent_coef is not None and th.equal(loaded.log_ent_coef, model.log_ent_coef)
    loaded.set_env(ReachTargetEnv(2))
    loaded.learn(20, reset_num_timesteps=False)


def test_fixed_beta_survives_save_load(tmp_path):
    model = _trained("CNFPolicy", 1, 0, ent_coef=0.3)
    model.save(tmp_path / "model")
    assert SACLite.load(tmp_path / "model")._current_ent_coef().item() == pytest.approx(0.3)


@pytest.mark.parametrize("policy", ["MultiInputPolicy", "MultiInputCNFPolicy", "MultiInputVQLPolicy"])
def test_multi_input_policies_train_on_dict_observations(policy):
    from stable_baselines3.common.envs import BitFlippingEnv

    env = BitFlippingEnv(n_bits=3, continuous=True, max_steps=3)
    model = SACLite(policy, env, **SMALL)
    model.learn(100)
    assert model._n_updates > 0


def test_cnf_with_one_dimensional_actions_on_pendulum():
    model = SACLite("CNFPolicy", gym.make("Pendulum-v1"), policy_kwargs=dict(actor_kwargs=dict(n_flow_layers=3)), **SMALL)
    model.learn(100)
    assert len(model.actor.flow.layers) == 3
