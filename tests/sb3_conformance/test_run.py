# Adapted from stable-baselines3 2.9.2, tests/test_run.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-stable-baselines3 in this folder.
# Changes: our algorithms (see algos.py) stand in for TD3 / SAC / DDPG; the tests of A2C, PPO and DQN only
# are left out; every change is commented with "sb3_stabq:".
import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

from sb3_stabq import SACLite

from .algos import ALL_ALGOS, AQL06, DETERMINISTIC_ALGOS, STOCHASTIC_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance

normal_action_noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))


# sb3_stabq: TD3, DDPG -> TD2GN, AQL06
@pytest.mark.parametrize("model_class", DETERMINISTIC_ALGOS)
@pytest.mark.parametrize(
    "action_noise",
    [normal_action_noise, OrnsteinUhlenbeckActionNoise(np.zeros(1), 0.1 * np.ones(1))],
)
def test_deterministic_pg(model_class, action_noise):
    """
    Test for DDPG and variants (TD3).
    """
    model = model_class(
        "MlpPolicy",
        "Pendulum-v1",
        policy_kwargs=dict(net_arch=[64, 64]),
        learning_starts=100,
        verbose=1,
        buffer_size=250,
        action_noise=action_noise,
    )
    model.learn(total_timesteps=200)


# sb3_stabq: test_a2c, test_advantage_normalization and test_ppo (on-policy algorithms) left out.


# sb3_stabq: SAC -> SACLite with its three policies
@pytest.mark.parametrize("model_class", STOCHASTIC_ALGOS)
@pytest.mark.parametrize("ent_coef", ["auto", 0.01, "auto_0.01"])
def test_sac(model_class, ent_coef):
    model = model_class(
        "MlpPolicy",
        "Pendulum-v1",
        policy_kwargs=dict(net_arch=[64, 64]),
        learning_starts=100,
        verbose=1,
        buffer_size=250,
        ent_coef=ent_coef,
        action_noise=NormalActionNoise(np.zeros(1), np.zeros(1)),
    )
    model.learn(total_timesteps=200)


# sb3_stabq: SAC -> all our algorithms; AQL uses one critic by design and must refuse n_critics != 1.
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("n_critics", [1, 3])
def test_n_critics(model_class, n_critics):
    # Test SAC with different number of critics, for TD3, n_critics=1 corresponds to DDPG
    kwargs = dict(
        policy_kwargs=dict(net_arch=[64, 64], n_critics=n_critics),
        learning_starts=100,
        buffer_size=10000,
        verbose=1,
    )
    if model_class is AQL06 and n_critics != 1:
        with pytest.raises(ValueError, match="n_critics"):
            model_class("MlpPolicy", "Pendulum-v1", **kwargs)
        return
    model = model_class("MlpPolicy", "Pendulum-v1", **kwargs)
    model.learn(total_timesteps=200)


# sb3_stabq: test_dqn left out (discrete actions).


# sb3_stabq: SAC -> all our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("train_freq", [4, (4, "step"), (1, "episode")])
def test_train_freq(tmp_path, model_class, train_freq):
    model = model_class(
        "MlpPolicy",
        "Pendulum-v1",
        policy_kwargs=dict(net_arch=[64, 64], n_critics=1),
        learning_starts=100,
        buffer_size=10000,
        verbose=1,
        train_freq=train_freq,
    )
    model.learn(total_timesteps=150)
    model.save(tmp_path / "test_save.zip")
    env = model.get_env()
    model = model_class.load(tmp_path / "test_save.zip", env=env)
    model.learn(total_timesteps=150)
    model = model_class.load(tmp_path / "test_save.zip", train_freq=train_freq, env=env)
    model.learn(total_timesteps=150)


# sb3_stabq: SAC -> all our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("train_freq", ["4", ("1", "episode"), "non_sense", (1, "close")])
def test_train_freq_fail(model_class, train_freq):
    with pytest.raises(ValueError):
        model = model_class(
            "MlpPolicy",
            "Pendulum-v1",
            policy_kwargs=dict(net_arch=[64, 64], n_critics=1),
            learning_starts=100,
            buffer_size=10000,
            verbose=1,
            train_freq=train_freq,
        )
        model.learn(total_timesteps=250)


# sb3_stabq: SAC, TD3, DDPG -> our algorithms, DQN left out. The original runs SAC with gSDE
# (use_sde=True, sde_sample_freq=4); SACLite has no gSDE, so that variant is kept as a skipped case and
# SACLite runs the TD3/DDPG branch of the test (no gSDE).
@pytest.mark.parametrize(
    "model_class",
    [
        *ALL_ALGOS,
        pytest.param(
            "SACLite+gSDE",
            marks=pytest.mark.skip(reason="gSDE (use_sde=True, sde_sample_freq=4): SAC has it, SACLite does not"),
        ),
    ],
)
def test_offpolicy_multi_env(model_class):
    kwargs = {}
    if model_class == "SACLite+gSDE":  # sb3_stabq: the skipped gSDE variant of the SAC branch
        model_class = SACLite
        kwargs["use_sde"] = True
        kwargs["sde_sample_freq"] = 4
    env_id = "Pendulum-v1"
    policy_kwargs = dict(net_arch=[64], n_critics=1)
    # Check auto-conversion to VectorizedActionNoise
    kwargs.update(action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)))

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
        **kwargs,
    )
    model.learn(total_timesteps=150)

    # Check that gradient_steps=-1 works as expected:
    # perform as many gradient_steps as transitions collected
    train_freq = 3
    model = model_class(
        "MlpPolicy",
        env,
        policy_kwargs=policy_kwargs,
        learning_starts=0,
        buffer_size=10000,
        verbose=0,
        train_freq=train_freq,
        gradient_steps=-1,
        **kwargs,
    )
    model.learn(total_timesteps=train_freq)
    assert model.logger.name_to_value["train/n_updates"] == train_freq * env.num_envs


# sb3_stabq: test_warn_dqn_multi_env (DQN) and test_ppo_warnings (PPO) left out.
