# Adapted from stable-baselines3 2.9.2, tests/test_spaces.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-stable-baselines3 in this folder.
# Changes: our algorithms (see algos.py) stand in for SAC / TD3 / DDPG; A2C, PPO and DQN are left out, and
# where SB3 runs them on discrete action spaces our algorithms must refuse those; SB3's TD3/SAC default
# learning_starts=100 (ours is 10_000) is passed where SB3 relies on it. Every change is commented with
# "sb3_stabq:".
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.spaces.space import Space
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_stabq import SACLite

from .algos import ALL_ALGOS, REPRESENTATIVE_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance

SB3_LEARNING_STARTS = 100  # sb3_stabq: SAC/TD3's default (ours is 10_000)

BOX_SPACE_FLOAT64 = spaces.Box(low=-1, high=1, shape=(2,), dtype=np.float64)
BOX_SPACE_FLOAT32 = spaces.Box(low=-1, high=1, shape=(2,), dtype=np.float32)


@dataclass
class DummyEnv(gym.Env):
    observation_space: Space
    action_space: Space

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            super().reset(seed=seed)
        return self.observation_space.sample(), {}


class DummyMultidimensionalAction(DummyEnv):
    def __init__(self):
        super().__init__(
            BOX_SPACE_FLOAT32,
            spaces.Box(low=-1, high=1, shape=(2, 2), dtype=np.float32),
        )


class DummyMultiBinary(DummyEnv):
    def __init__(self, n):
        super().__init__(
            spaces.MultiBinary(n),
            BOX_SPACE_FLOAT32,
        )


class DummyMultiDiscreteSpace(DummyEnv):
    def __init__(self, nvec):
        super().__init__(
            spaces.MultiDiscrete(nvec),
            BOX_SPACE_FLOAT32,
        )


@pytest.mark.parametrize(
    "env",
    [
        DummyMultiDiscreteSpace([4, 3]),
        DummyMultiBinary(8),
        DummyMultiBinary((3, 2)),
        DummyMultidimensionalAction(),
    ],
)
def test_env(env):
    # Check the env used for testing
    check_env(env, skip_render_check=True)


# sb3_stabq: [SAC, TD3, DQN] -> TD2GN, SACLite (the observation preprocessing is shared by all our algorithms)
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
@pytest.mark.parametrize("env", [DummyMultiDiscreteSpace([4, 3]), DummyMultiBinary(8), DummyMultiBinary((3, 2))])
def test_identity_spaces(model_class, env):
    """
    Additional tests for DQ/SAC/TD3 to check observation space support
    for MultiDiscrete and MultiBinary.
    """
    env = gym.wrappers.TimeLimit(env, max_episode_steps=100)

    model = model_class(
        "MlpPolicy", env, gamma=0.5, seed=1, policy_kwargs=dict(net_arch=[64]), learning_starts=SB3_LEARNING_STARTS
    )
    model.learn(total_timesteps=500)

    evaluate_policy(model, env, n_eval_episodes=5, warn=False)


# sb3_stabq: [A2C, DDPG, DQN, PPO, SAC, TD3] -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("env", ["Pendulum-v1", "CartPole-v1", DummyMultidimensionalAction()])
def test_action_spaces(model_class, env):
    kwargs = {}
    # sb3_stabq: the SAC/DDPG/TD3 branch
    supported_action_space = env == "Pendulum-v1" or isinstance(env, DummyMultidimensionalAction)
    kwargs["learning_starts"] = 2
    kwargs["train_freq"] = 32

    if supported_action_space:
        model = model_class("MlpPolicy", env, **kwargs)
        if isinstance(env, DummyMultidimensionalAction):
            model.learn(64)
    else:
        with pytest.raises(AssertionError):
            model_class("MlpPolicy", env)


@pytest.mark.skip(reason="gSDE (use_sde, sde_sample_freq, use_sde_at_warmup): SAC has it, SACLite does not")
def test_sde_multi_dim():
    SACLite(  # sb3_stabq: SAC -> SACLite
        "MlpPolicy",
        DummyMultidimensionalAction(),
        learning_starts=10,
        use_sde=True,
        sde_sample_freq=2,
        use_sde_at_warmup=True,
    ).learn(20)


# sb3_stabq: [A2C, PPO, DQN] -> our algorithms, which must refuse Taxi's Discrete action space
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("env", ["Taxi-v3"])
def test_discrete_obs_space(model_class, env):

    env = _make_env_safe(env, n_envs=2, seed=0)
    kwargs = {}
    kwargs = dict(buffer_size=1000, learning_starts=100)
    with pytest.raises(AssertionError, match="action space"):
        model_class("MlpPolicy", env, **kwargs).learn(256)


# sb3_stabq: [SAC, TD3, PPO, DDPG, A2C] -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize(
    "obs_space",
    [
        BOX_SPACE_FLOAT32,
        BOX_SPACE_FLOAT64,
        spaces.Dict({"a": BOX_SPACE_FLOAT32, "b": BOX_SPACE_FLOAT32}),
        spaces.Dict({"a": BOX_SPACE_FLOAT32, "b": BOX_SPACE_FLOAT64}),
    ],
)
@pytest.mark.parametrize(
    "action_space",
    [
        BOX_SPACE_FLOAT32,
        BOX_SPACE_FLOAT64,
    ],
)
def test_float64_action_space(model_class, obs_space, action_space):
    env = DummyEnv(obs_space, action_space)
    env = gym.wrappers.TimeLimit(env, max_episode_steps=200)
    if isinstance(env.observation_space, spaces.Dict):  # noqa: SIM108
        policy = "MultiInputPolicy"
    else:
        policy = "MlpPolicy"

    # sb3_stabq: the off-policy branch
    kwargs = dict(learning_starts=60, policy_kwargs=dict(net_arch=[12]))

    model = model_class(policy, env, **kwargs)
    model.learn(64)
    initial_obs, _ = env.reset()
    action, _ = model.predict(initial_obs, deterministic=False)
    assert action.dtype == env.action_space.dtype


# sb3_stabq: A2C -> our algorithms, which refuse any MultiBinary action space (only Box is supported)
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_multidim_binary_not_supported(model_class):
    env = DummyEnv(BOX_SPACE_FLOAT32, spaces.MultiBinary([2, 3]))
    with pytest.raises(AssertionError, match=r"MultiBinary\(.*\) was provided"):
        model_class("MlpPolicy", env)


def _make_env_safe(env_id, **kwargs):
    try:
        return make_vec_env(env_id, **kwargs)
    except gym.error.DeprecatedEnv:
        # map deprecated to new (better extendability for this)
        fallback_map = {
            # as of gymnasium 1.3.0 Taxi-v3 is deprecated
            "Taxi-v3": "Taxi-v4",
        }
        if env_id in fallback_map:
            return make_vec_env(fallback_map[env_id], **kwargs)
        raise
