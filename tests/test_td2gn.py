import gymnasium as gym
import numpy as np
import pytest
import torch as th
from envs import NaNRewardAfter
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.envs import BitFlippingEnv
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.noise import NormalActionNoise

from sb3_stabq import AQL, TD2GN, AQLThesis, ModelLoadError, NonFiniteLossError, TD2GNThesis
from sb3_stabq.networks.layers import FeatureGroupNorm

SMALL = dict(learning_starts=50, batch_size=32, buffer_size=2_000, policy_kwargs=dict(net_arch=[32, 32], norm_groups=4))


def _small(**overrides):
    kwargs = {**SMALL, **overrides}
    kwargs["policy_kwargs"] = {**SMALL["policy_kwargs"], **overrides.get("policy_kwargs", {})}
    return kwargs


def test_defaults_are_the_thesis_configuration_with_the_kept_levers():
    model = TD2GN("MlpPolicy", "Pendulum-v1")
    assert (model.learning_rate, model.batch_size, model.buffer_size, model.learning_starts) == (1e-3, 256, 1_000_000, 10_000)
    assert (model.gamma, model.tau, model.gradient_steps, model.train_freq.frequency) == (0.99, 0.02, 1, 1)
    assert (model.target_policy_noise, model.target_noise_clip, model.actor_noise, model.asymmetry) == (0.2, 0.3, 0.2, 0.5)
    assert isinstance(model.action_noise, NormalActionNoise)
    assert np.allclose(model.action_noise._sigma, 0.2)
    assert model.critic.n_critics == 2
    hidden = model.critic.q_net.hidden
    assert [type(m).__name__ for m in hidden] == ["EnsembleLinear", "FeatureGroupNorm", "ReLU"] * 2
    assert [m.out_features for m in hidden if hasattr(m, "out_features")] == [256, 256]
    assert all(m.n_groups == 16 for m in hidden if isinstance(m, FeatureGroupNorm))
    actor = [type(m).__name__ for m in model.actor.latent]
    assert actor == ["Linear", "FeatureGroupNorm", "ReLU"] * 2 and model.policy_defaults == {"actor_norm": "group"}
    # the thesis' configuration (section 3.2), one name away
    thesis = TD2GNThesis("MlpPolicy", "Pendulum-v1")
    assert (thesis.learning_rate, thesis.tau, thesis.actor_noise) == (3e-4, 0.005, 0.2)
    assert (thesis.policy_kwargs, thesis.policy_defaults) == ({}, {"actor_norm": None})
    assert not any(isinstance(m, FeatureGroupNorm) for m in thesis.actor.modules())
    aql_thesis = AQLThesis("MlpPolicy", "Pendulum-v1", asymmetry=0.6)
    assert (aql_thesis.learning_rate, aql_thesis.tau, aql_thesis.critic.n_critics) == (3e-4, 0.005, 1)
    aql = AQL("MlpPolicy", "Pendulum-v1", asymmetry=0.6)
    assert (aql.learning_rate, aql.tau, aql.actor.actor_norm) == (1e-3, 0.02, "group")


def test_policy_kwargs_keep_the_default_actor_norm_unless_given():
    partial = TD2GN("MlpPolicy", "Pendulum-v1", **_small())
    assert partial.policy_kwargs == SMALL["policy_kwargs"]  # as given, as SB3's load(..., policy_kwargs=) expects
    assert any(isinstance(m, FeatureGroupNorm) for m in partial.actor.modules())
    thesis = TD2GNThesis("MlpPolicy", "Pendulum-v1", **_small())
    assert not any(isinstance(m, FeatureGroupNorm) for m in thesis.actor.modules())
    plain = TD2GN("MlpPolicy", "Pendulum-v1", **_small(policy_kwargs=dict(actor_norm=None)))
    assert not any(isinstance(m, FeatureGroupNorm) for m in plain.actor.modules())


def test_a_model_saved_before_the_defaults_changed_loads_as_it_was_built(tmp_path):
    # Such a file has no policy_defaults: its actor had the policy's own default (None), not a GroupNorm.
    old = TD2GNThesis("MlpPolicy", "Pendulum-v1", **_small())
    del old.policy_defaults
    old.save(tmp_path / "old")
    observations = np.stack([old.observation_space.sample() for _ in range(16)])

    def actions(model):
        return model.predict(observations, deterministic=True)[0]

    for cls in (TD2GN, TD2GNThesis):
        loaded = cls.load(tmp_path / "old")
        assert not any(isinstance(m, FeatureGroupNorm) for m in loaded.actor.modules())
        assert np.array_equal(actions(loaded), actions(old))
    new = TD2GN("MlpPolicy", "Pendulum-v1", **_small())
    new.save(tmp_path / "new")
    loaded = TD2GNThesis.load(tmp_path / "new")  # one algorithm: either class loads either file
    assert any(isinstance(m, FeatureGroupNorm) for m in loaded.actor.modules())
    assert np.array_equal(actions(loaded), actions(new))


def test_tau_one_keeps_no_target_network_and_trains():
    model = TD2GN("MlpPolicy", "Pendulum-v1", tau=1.0, **_small())
    assert model.critic_target is None
    assert not any(name.startswith("critic_target") for name in model.policy.state_dict())
    before = [p.clone() for p in model.critic.parameters()]
    model.learn(100)
    assert any(not th.equal(b, p) for b, p in zip(before, model.critic.parameters(), strict=True))


def test_target_critic_is_an_ema_of_the_critic():
    model = TD2GN("MlpPolicy", "Pendulum-v1", tau=0.1, **_small())
    target_before = [p.clone() for p in model.critic_target.parameters()]
    model.learn(51)  # exactly one gradient step
    assert model._n_updates == 1
    for before, online, target in zip(target_before, model.critic.parameters(), model.critic_target.parameters(), strict=True):
        assert th.allclose(target, 0.9 * before + 0.1 * online, atol=1e-6)


def test_training_logs_losses_and_q():
    model = TD2GN("MlpPolicy", "Pendulum-v1", **_small())
    model.learn(100)
    logged = model.logger.name_to_value
    for key in ("train/critic_loss", "train/actor_loss", "train/q_mean"):
        assert key in logged and np.isfinite(logged[key])


def test_residual_critic_and_normalized_actor_train():
    model = TD2GN(
        "MlpPolicy",
        "Pendulum-v1",
        **_small(
            policy_kwargs=dict(
                critic_arch="residual", n_blocks=2, residual_widths=(64, 32), critic_norm="layer", actor_norm="group"
            )
        ),
    )
    assert any(isinstance(m, FeatureGroupNorm) for m in model.actor.modules())
    model.learn(80)
    assert model.critic(th.zeros(4, 3), th.zeros(4, 1)).shape == (2, 4, 1)


def test_n_step_returns_train():
    TD2GN("MlpPolicy", "Pendulum-v1", n_steps=3, **_small()).learn(100)


def test_save_load_predicts_identical_actions(tmp_path):
    model = AQL("MlpPolicy", "Pendulum-v1", asymmetry=0.7, **_small())
    model.learn(100)
    obs = np.random.default_rng(0).normal(size=(20, 3)).astype(np.float32)
    actions, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model")
    loaded = AQL.load(tmp_path / "model")
    assert loaded.asymmetry == 0.7 and loaded.critic.n_critics == 1
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], actions)
    for key, value in model.policy.state_dict().items():
        assert th.equal(value, loaded.policy.state_dict()[key])


def test_save_with_replay_buffer_load_and_continue(tmp_path):
    model = TD2GN("MlpPolicy", "Pendulum-v1", tau=1.0, **_small())
    model.learn(120)
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffer")
    loaded = TD2GN.load(tmp_path / "model", env=gym.make("Pendulum-v1"))
    loaded.load_replay_buffer(tmp_path / "buffer")
    assert loaded.replay_buffer.size() == model.replay_buffer.size() == 120
    assert loaded.num_timesteps == 120 and loaded.critic_target is None
    # continuing the run: no new warm-up, the timestep counter and the optimizer state carry on
    assert loaded.actor.optimizer.state_dict()["state"]
    updates = loaded._n_updates
    loaded.learn(60, reset_num_timesteps=False)
    assert loaded.num_timesteps == 180
    assert loaded._n_updates == updates + 60
    assert loaded.replay_buffer.size() == 180


def test_truncated_model_file_gives_clear_error(tmp_path):
    model = TD2GN("MlpPolicy", "Pendulum-v1", **_small())
    model.save(tmp_path / "model.zip")
    data = (tmp_path / "model.zip").read_bytes()
    (tmp_path / "truncated.zip").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelLoadError, match="truncated, corrupted"):
        TD2GN.load(tmp_path / "truncated.zip")


def test_corrupted_model_file_gives_clear_error(tmp_path):
    model = TD2GN("MlpPolicy", "Pendulum-v1", **_small())
    model.save(tmp_path / "model.zip")
    data = bytearray((tmp_path / "model.zip").read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)
    (tmp_path / "corrupted.zip").write_bytes(bytes(data))
    with pytest.raises(ModelLoadError, match="truncated, corrupted"):
        TD2GN.load(tmp_path / "corrupted.zip")


def test_truncated_replay_buffer_gives_clear_error(tmp_path):
    model = TD2GN("MlpPolicy", "Pendulum-v1", **_small())
    model.learn(60)
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    data = (tmp_path / "buffer.pkl").read_bytes()
    (tmp_path / "buffer.pkl").write_bytes(data[: len(data) // 3])
    with pytest.raises(ModelLoadError, match="replay buffer"):
        model.load_replay_buffer(tmp_path / "buffer.pkl")


@pytest.mark.parametrize("alpha", [0.0, 1.0, 1.2])
def test_asymmetry_outside_open_interval_fails_at_construction(alpha):
    with pytest.raises(ValueError, match=r"asymmetry=.* outside \(0, 1\)"):
        TD2GN("MlpPolicy", "Pendulum-v1", asymmetry=alpha)


def test_explicit_group_count_not_dividing_width_fails_at_construction():
    with pytest.raises(ValueError, match=r"norm_groups=16 cannot split a layer of width 100.*norm_groups=None"):
        TD2GN("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[100, 100], norm_groups=16))


def test_n_critics_below_one_fails_at_construction():
    with pytest.raises(ValueError, match="n_critics >= 1"):
        TD2GN("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(n_critics=0))


def test_discrete_action_space_is_rejected():
    with pytest.raises(AssertionError, match="Box"):
        TD2GN("MlpPolicy", "CartPole-v1")


def test_unknown_policy_and_norm_are_rejected():
    with pytest.raises(ValueError, match="unknown"):
        TD2GN("NoSuchPolicy", "Pendulum-v1")
    with pytest.raises(ValueError, match="critic_norm='batch'"):
        TD2GN("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(critic_norm="batch"))


@pytest.mark.parametrize("tau", [-0.1, 1.5])
def test_bad_tau_is_rejected(tau):
    with pytest.raises(ValueError, match=rf"tau={tau} must be in \[0, 1\]"):
        TD2GN("MlpPolicy", "Pendulum-v1", tau=tau)


def test_aql_requires_asymmetry_and_one_critic():
    with pytest.raises(ValueError, match="AQL needs asymmetry"):
        AQL("MlpPolicy", "Pendulum-v1")
    with pytest.raises(ValueError, match="AQL uses one critic"):
        AQL("MlpPolicy", "Pendulum-v1", asymmetry=0.6, policy_kwargs=dict(n_critics=2))
    assert AQL("MlpPolicy", "Pendulum-v1", asymmetry=0.6).critic.n_critics == 1


def test_non_finite_loss_stops_with_the_timestep():
    model = TD2GN("MlpPolicy", NaNRewardAfter(gym.make("Pendulum-v1"), after=60), **_small())
    params_before = [p.clone() for p in model.critic.parameters()]
    with pytest.raises(NonFiniteLossError, match=r"critic loss is nan at timestep \d+"):
        model.learn(200)
    assert 60 < model.num_timesteps < 200
    assert all(th.isfinite(p).all() for p in model.critic.parameters())
    assert any(not th.equal(b, p) for b, p in zip(params_before, model.critic.parameters(), strict=True))


def test_non_finite_loss_can_be_skipped():
    model = TD2GN("MlpPolicy", NaNRewardAfter(gym.make("Pendulum-v1"), after=60), on_non_finite="skip", **_small())
    model.learn(200)
    assert model.skipped_updates > 0
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


def test_multi_input_policy_with_her_on_continuous_bit_flipping():
    env = BitFlippingEnv(n_bits=4, continuous=True, max_steps=4)
    model = TD2GN(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future"),
        **_small(learning_starts=40),
    )
    model.learn(200)
    assert model._n_updates > 100
    mean_return, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=2)
    assert np.isfinite(mean_return)


def test_vectorized_envs_train():
    from stable_baselines3.common.env_util import make_vec_env

    model = TD2GN("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), **_small())
    model.learn(120)
    assert model.num_timesteps >= 120
