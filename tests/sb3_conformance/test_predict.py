# Adapted from stable-baselines3 2.9.2, tests/test_predict.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-stable-baselines3 in this folder.
# Changes: our algorithms (see algos.py) stand in for TD3 / SAC (and for PPO in the checks that every
# algorithm shares); they must refuse CartPole's Discrete action space; DQN-only tests are left out; where
# SB3 relies on TD3/SAC's default learning_starts=100 (ours is 10_000) it is passed explicitly. Every change
# is commented with "sb3_stabq:".
import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.utils import get_device
from stable_baselines3.common.vec_env import DummyVecEnv

from .algos import ALL_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance

# sb3_stabq: [PPO, A2C, TD3, SAC, DQN] -> our algorithms
MODEL_LIST = ALL_ALGOS
SB3_LEARNING_STARTS = 100  # sb3_stabq: SAC/TD3's default (ours is 10_000)


class SubClassedBox(spaces.Box):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)


class CustomSubClassedSpaceEnv(gym.Env):
    def __init__(self):
        super().__init__()
        self.observation_space = SubClassedBox(-1, 1, shape=(2,), dtype=np.float32)
        self.action_space = SubClassedBox(-1, 1, shape=(2,), dtype=np.float32)

    def reset(self, seed=None):
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, np.random.rand() > 0.5, False, {}


@pytest.mark.parametrize("env_cls", [CustomSubClassedSpaceEnv])
def test_env(env_cls):
    # Check the env used for testing
    check_env(env_cls(), skip_render_check=True)


@pytest.mark.parametrize("model_class", MODEL_LIST)
def test_auto_wrap(model_class):
    """Test auto wrapping of env into a VecEnv."""
    # sb3_stabq: no DQN, always Pendulum
    env_id = "Pendulum-v1"
    env = gym.make(env_id)
    model = model_class("MlpPolicy", env, learning_starts=SB3_LEARNING_STARTS)
    model.learn(100)


@pytest.mark.parametrize("model_class", MODEL_LIST)
@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
@pytest.mark.parametrize("device", ["cpu", "cuda", "auto"])
def test_predict(model_class, env_id, device):
    if env_id == "CartPole-v1":
        # sb3_stabq: SB3 returns here for SAC/TD3; our algorithms must refuse the Discrete action space
        with pytest.raises(AssertionError):
            model_class("MlpPolicy", env_id, device=device)
        return

    if device == "cuda" and not th.cuda.is_available():
        pytest.skip("CUDA not available")

    # Test detection of different shapes by the predict method
    model = model_class("MlpPolicy", env_id, device=device)
    # Check that the policy is on the right device
    assert get_device(device).type == model.policy.device.type

    env = gym.make(env_id)
    vec_env = DummyVecEnv([lambda: gym.make(env_id), lambda: gym.make(env_id)])

    obs, _ = env.reset()
    action, _ = model.predict(obs)
    assert isinstance(action, np.ndarray)
    assert action.shape == env.action_space.shape
    assert env.action_space.contains(action)

    vec_env_obs = vec_env.reset()
    action, _ = model.predict(vec_env_obs)
    assert isinstance(action, np.ndarray)
    assert action.shape[0] == vec_env_obs.shape[0]

    # sb3_stabq: the DQN-only check of epsilon-greedy exploration is left out


# sb3_stabq: test_dqn_epsilon_greedy (DQN) left out.


# sb3_stabq: [A2C, SAC, PPO, TD3] -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_subclassed_space_env(model_class):
    env = CustomSubClassedSpaceEnv()
    model = model_class("MlpPolicy", env, policy_kwargs=dict(net_arch=[32]), learning_starts=SB3_LEARNING_STARTS)
    model.learn(300)
    obs, _ = env.reset()
    env.step(model.predict(obs))


# sb3_stabq: PPO (CartPole) -> our algorithms (Pendulum)
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_mixing_gym_vecenv_api(model_class):
    env = gym.make("Pendulum-v1")
    model = model_class("MlpPolicy", env)
    # Reset return a tuple (obs, info)
    wrong_obs = env.reset()
    with pytest.raises(ValueError, match=r"mixing Gym API"):
        model.predict(wrong_obs)
