# Adapted from sb3-contrib 2.9.2, tests/test_run.py.
# Copyright (c) 2020 Stable-Baselines Team. MIT licence: see LICENSE-sb3-contrib in this folder.
# Changes: our algorithms (see algos.py) stand in for the continuous-action off-policy algorithms TQC and
# CrossQ, and in the base-class check of stats_window_size (TRPO, QRDQN, MaskablePPO in sb3-contrib); the
# tests of ARS, TRPO, QRDQN and MaskablePPO only are left out. Every change is commented with "sb3_stabq:".
import gymnasium as gym
import pytest
from stable_baselines3.common.env_util import make_vec_env

from .algos import ALL_ALGOS, AQL06, STOCHASTIC_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance


# sb3_stabq: CrossQ -> our algorithms; renorm_warmup_steps (CrossQ's BatchRenorm) has no counterpart
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_crossq(model_class):
    model = model_class(
        "MlpPolicy",
        "Pendulum-v1",
        learning_starts=100,
        n_steps=3,
        verbose=1,
        policy_kwargs=dict(net_arch=[32]),
    )
    model.learn(total_timesteps=110)


# sb3_stabq: TQC -> SACLite with its three policies
@pytest.mark.parametrize("model_class", STOCHASTIC_ALGOS)
@pytest.mark.parametrize("ent_coef", ["auto", 0.01, "auto_0.01"])
def test_tqc(model_class, ent_coef):
    model = model_class(
        "MlpPolicy",
        "Pendulum-v1",
        policy_kwargs=dict(net_arch=[64, 64]),
        learning_starts=100,
        verbose=1,
        ent_coef=ent_coef,
    )
    model.learn(total_timesteps=110, progress_bar=True)


# sb3_stabq: TQC -> our algorithms; AQL uses one critic by design and must refuse n_critics != 1
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("n_critics", [1, 3])
def test_n_critics(model_class, n_critics):
    # Test TQC with different number of critics
    kwargs = dict(
        policy_kwargs=dict(net_arch=[64], n_critics=n_critics),
        learning_starts=100,
        verbose=1,
    )
    if model_class is AQL06 and n_critics != 1:
        with pytest.raises(ValueError, match="n_critics"):
            model_class("MlpPolicy", "Pendulum-v1", **kwargs)
        return
    model = model_class("MlpPolicy", "Pendulum-v1", **kwargs)
    model.learn(total_timesteps=110)


# sb3_stabq: [TQC, CrossQ] -> SACLite with its three policies; kept and skipped (no gSDE)
@pytest.mark.skip(reason="gSDE (use_sde=True, policy.reset_noise, actor.get_std): TQC/CrossQ have it, SACLite does not")
@pytest.mark.parametrize("model_class", STOCHASTIC_ALGOS)
def test_sde(model_class):
    model = model_class(
        "MlpPolicy",
        "Pendulum-v1",
        policy_kwargs=dict(net_arch=[16]),
        use_sde=True,
        learning_starts=100,
        verbose=1,
    )
    model.learn(total_timesteps=110)
    model.policy.reset_noise()
    model.policy.actor.get_std()


# sb3_stabq: test_qrdqn, test_trpo, test_trpo_params, test_ars, test_ars_multi_env and test_ars_n_top
# (discrete-action or on-policy/ES algorithms) left out.


# sb3_stabq: [TQC, QRDQN] -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_offpolicy_multi_env(model_class):
    # sb3_stabq: the TQC branch
    env_id = "Pendulum-v1"
    policy_kwargs = dict(net_arch=[64], n_critics=1)

    def make_env():
        env = gym.make(env_id)
        # to check that the code handling timeouts runs
        env = gym.wrappers.TimeLimit(env, 50)
        return env

    env = make_vec_env(make_env, n_envs=2)
    model = model_class(
        "MlpPolicy",
        env,
        policy_kwargs=policy_kwargs,
        learning_starts=100,
        buffer_size=10000,
        verbose=0,
        train_freq=5,
    )
    model.learn(total_timesteps=150)


# sb3_stabq: test_advantage_normalization (MaskablePPO) left out.


# sb3_stabq: [TRPO, QRDQN, MaskablePPO] -> our algorithms (on Pendulum)
@pytest.mark.parametrize("algo", ALL_ALGOS)
@pytest.mark.parametrize("stats_window_size", [1, 42])
def test_ep_buffers_stats_window_size(algo, stats_window_size):
    """Set stats_window_size for logging to non-default value and check if
    ep_info_buffer and ep_success_buffer are initialized to the correct length"""
    env = "Pendulum-v1"
    model = algo("MlpPolicy", env, stats_window_size=stats_window_size)
    model.learn(total_timesteps=10)
    assert model.ep_info_buffer.maxlen == stats_window_size
    assert model.ep_success_buffer.maxlen == stats_window_size
