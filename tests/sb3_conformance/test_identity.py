# Adapted from stable-baselines3 2.9.2, tests/test_identity.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-stable-baselines3 in this folder.
# Changes: our algorithms (see algos.py) stand in for SAC / DDPG / TD3; in test_discrete (A2C, PPO, DQN in
# SB3) they must refuse the discrete action spaces; SB3's TD3/SAC default learning_starts=100 (ours is
# 10_000) is passed explicitly. Every change is commented with "sb3_stabq:".
import numpy as np
import pytest
from stable_baselines3.common.envs import IdentityEnv, IdentityEnvBox, IdentityEnvMultiBinary, IdentityEnvMultiDiscrete
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv

from .algos import ALL_ALGOS, DETERMINISTIC_ALGOS, STOCHASTIC_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance

DIM = 4


# sb3_stabq: [A2C, PPO, DQN] -> our algorithms, which support only Box action spaces and must refuse these
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("env", [IdentityEnv(DIM), IdentityEnvMultiDiscrete(DIM), IdentityEnvMultiBinary(DIM)])
def test_discrete(model_class, env):
    env_ = DummyVecEnv([lambda: env])
    with pytest.raises(AssertionError, match="action space"):
        model_class("MlpPolicy", env_, gamma=0.4, learning_rate=0.002, seed=3)


# sb3_stabq: [A2C, PPO, SAC, DDPG, TD3] -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_continuous(model_class):
    env = IdentityEnvBox(eps=0.5)

    # sb3_stabq: SAC, TD3, DDPG: 400
    n_steps = 400

    kwargs = dict(policy_kwargs=dict(net_arch=[64, 64]), seed=0, gamma=0.95)
    kwargs["learning_starts"] = 100  # sb3_stabq: SAC/TD3's default (ours is 10_000)

    # sb3_stabq: the TD3 branch for our deterministic policies
    if model_class in DETERMINISTIC_ALGOS:
        n_actions = 1
        action_noise = NormalActionNoise(mean=np.zeros(n_actions), sigma=0.1 * np.ones(n_actions))
        kwargs["action_noise"] = action_noise
    else:
        assert model_class in STOCHASTIC_ALGOS

    model = model_class("MlpPolicy", env, learning_rate=1e-3, **kwargs).learn(n_steps)

    evaluate_policy(model, env, n_eval_episodes=20, reward_threshold=90, warn=False)
