# Adapted from stable-baselines3 2.9.2, tests/test_dict_env.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-stable-baselines3 in this folder.
# Changes: our algorithms (see algos.py) stand in for SAC / TD3 / DDPG, and for PPO in the checks that every
# algorithm shares (policy hints, nested Dict spaces); the A2C/PPO-only test_goal_env and the DQN/A2C/PPO
# cases are left out; SB3's TD3/SAC default learning_starts=100 (ours is 10_000) is passed where SB3 relies
# on it. Every change is commented with "sb3_stabq:".
import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import BitFlippingEnv, SimpleMultiObsEnv
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecFrameStack, VecNormalize

from sb3_stabq import SACLite

from .algos import ALL_ALGOS, REPRESENTATIVE_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance

SB3_LEARNING_STARTS = 100  # sb3_stabq: SAC/TD3's default (ours is 10_000)


class DummyDictEnv(gym.Env):
    """Custom Environment for testing purposes only"""

    metadata = {"render_modes": ["human"]}  # noqa: RUF012

    def __init__(
        self,
        use_discrete_actions=False,
        channel_last=False,
        nested_dict_obs=False,
        vec_only=False,
    ):
        super().__init__()
        if use_discrete_actions:
            self.action_space = spaces.Discrete(3)
        else:
            self.action_space = spaces.Box(low=-1, high=1, shape=(2,), dtype=np.float32)
        N_CHANNELS = 1
        HEIGHT = 36
        WIDTH = 36

        if channel_last:  # noqa: SIM108
            obs_shape = (HEIGHT, WIDTH, N_CHANNELS)
        else:
            obs_shape = (N_CHANNELS, HEIGHT, WIDTH)

        self.observation_space = spaces.Dict(
            {
                # Image obs
                "img": spaces.Box(low=0, high=255, shape=obs_shape, dtype=np.uint8),
                # Vector obs
                "vec": spaces.Box(low=-1, high=1, shape=(2,), dtype=np.float32),
                # Discrete obs
                "discrete": spaces.Discrete(4),
            }
        )

        # For checking consistency with normal MlpPolicy
        if vec_only:
            self.observation_space = spaces.Dict(
                {
                    # Vector obs
                    "vec": spaces.Box(low=-1, high=1, shape=(2,), dtype=np.float32),
                }
            )

        if nested_dict_obs:
            # Add dictionary observation inside observation space
            self.observation_space.spaces["nested-dict"] = spaces.Dict({"nested-dict-discrete": spaces.Discrete(4)})

    def seed(self, seed=None):
        if seed is not None:
            self.observation_space.seed(seed)

    def step(self, action):
        reward = 0.0
        terminated = truncated = False
        return self.observation_space.sample(), reward, terminated, truncated, {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.observation_space.seed(seed)
        return self.observation_space.sample(), {}

    def render(self):
        pass


@pytest.mark.parametrize("use_discrete_actions", [True, False])
@pytest.mark.parametrize("channel_last", [True, False])
@pytest.mark.parametrize("nested_dict_obs", [True, False])
@pytest.mark.parametrize("vec_only", [True, False])
def test_env(use_discrete_actions, channel_last, nested_dict_obs, vec_only):
    # Check the env used for testing
    if nested_dict_obs:
        with pytest.warns(UserWarning, match=r"Nested observation spaces are not supported"):
            check_env(DummyDictEnv(use_discrete_actions, channel_last, nested_dict_obs, vec_only))
    else:
        check_env(DummyDictEnv(use_discrete_actions, channel_last, nested_dict_obs, vec_only))


# sb3_stabq: PPO -> our algorithms (on the continuous BitFlippingEnv)
@pytest.mark.parametrize("model_class", ALL_ALGOS)
@pytest.mark.parametrize("policy", ["MlpPolicy", "CnnPolicy"])
def test_policy_hint(model_class, policy):
    # Common mistake: using the wrong policy
    with pytest.raises(ValueError):
        model_class(policy, BitFlippingEnv(n_bits=4, continuous=True))


# sb3_stabq: test_goal_env (PPO/A2C, which cannot use the HER replay buffer) left out.


# sb3_stabq: [PPO, A2C, DQN, DDPG, SAC, TD3] -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_consistency(model_class):
    """
    Make sure that dict obs with vector only vs using flatten obs is equivalent.
    This ensures notable that the network architectures are the same.
    """
    use_discrete_actions = False  # sb3_stabq: no DQN
    dict_env = DummyDictEnv(use_discrete_actions=use_discrete_actions, vec_only=True)
    dict_env.seed(10)
    dict_env = gym.wrappers.TimeLimit(dict_env, 100)
    env = gym.wrappers.FlattenObservation(dict_env)
    obs, _ = dict_env.reset()

    n_steps = 128

    # sb3_stabq: the off-policy branch
    # Avoid memory error when using replay buffer
    # Reduce the size of the features and make learning faster
    kwargs = dict(
        buffer_size=100,
        train_freq=8,
        gradient_steps=1,
        learning_starts=SB3_LEARNING_STARTS,  # sb3_stabq
    )

    kwargs["policy_kwargs"] = dict(net_arch=[8, 8])
    dict_model = model_class("MultiInputPolicy", dict_env, gamma=0.5, seed=1, **kwargs)
    action_before_learning_1, _ = dict_model.predict(obs, deterministic=True)
    dict_model.learn(total_timesteps=n_steps)

    # The cnn is not used in this test anyway
    normal_model = model_class("MlpPolicy", env, gamma=0.5, seed=1, **kwargs)
    action_before_learning_2, _ = normal_model.predict(obs["vec"], deterministic=True)
    normal_model.learn(total_timesteps=n_steps)

    action_1, _ = dict_model.predict(obs, deterministic=True)
    action_2, _ = normal_model.predict(obs["vec"], deterministic=True)

    assert np.allclose(action_before_learning_1, action_before_learning_2)
    assert np.allclose(action_1, action_2)


# sb3_stabq: [PPO, A2C, DQN, DDPG, SAC, TD3] -> TD2GN, SACLite (the observation handling is shared by all
# our algorithms; test_consistency and test_her.py run them all on Dict observations)
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
@pytest.mark.parametrize("channel_last", [False, True])
def test_dict_spaces(model_class, channel_last):
    """
    Additional tests for PPO/A2C/SAC/DDPG/TD3/DQN to check observation space support
    with mixed observation.
    """
    use_discrete_actions = False  # sb3_stabq: SAC, TD3, DDPG
    env = DummyDictEnv(use_discrete_actions=use_discrete_actions, channel_last=channel_last)
    env = gym.wrappers.TimeLimit(env, 100)

    kwargs = {}
    n_steps = 128

    # sb3_stabq: the off-policy branch
    # Avoid memory error when using replay buffer
    # Reduce the size of the features and make learning faster
    kwargs = dict(
        buffer_size=250,
        policy_kwargs=dict(
            net_arch=[16],
            features_extractor_kwargs=dict(cnn_output_dim=16),
        ),
        train_freq=8,
        gradient_steps=1,
        learning_starts=SB3_LEARNING_STARTS,  # sb3_stabq
    )

    model = model_class("MultiInputPolicy", env, gamma=0.5, seed=1, **kwargs)

    model.learn(total_timesteps=n_steps)

    evaluate_policy(model, env, n_eval_episodes=5, warn=False)


# sb3_stabq: [PPO, A2C, SAC, DQN] -> SACLite
@pytest.mark.parametrize("model_class", [SACLite])
def test_multiprocessing(model_class):
    use_discrete_actions = False  # sb3_stabq: SAC

    def make_env():
        env = DummyDictEnv(use_discrete_actions=use_discrete_actions, channel_last=False)
        env = gym.wrappers.TimeLimit(env, 50)
        return env

    env = make_vec_env(make_env, n_envs=2, vec_env_cls=SubprocVecEnv)

    kwargs = {}
    n_steps = 128

    # sb3_stabq: the SAC/TD3/DQN branch
    kwargs = dict(
        buffer_size=500,
        policy_kwargs=dict(
            net_arch=[16],
            features_extractor_kwargs=dict(cnn_output_dim=16),
        ),
        train_freq=5,
        learning_starts=SB3_LEARNING_STARTS,  # sb3_stabq
    )

    model = model_class("MultiInputPolicy", env, gamma=0.5, seed=1, **kwargs)

    model.learn(total_timesteps=n_steps)


# sb3_stabq: [PPO, A2C, DQN, DDPG, SAC, TD3] -> TD2GN, SACLite (the observation handling is shared by all
# our algorithms; test_consistency and test_her.py run them all on Dict observations)
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
@pytest.mark.parametrize("channel_last", [False, True])
def test_dict_vec_framestack(model_class, channel_last):
    """
    Additional tests for PPO/A2C/SAC/DDPG/TD3/DQN to check observation space support
    for Dictionary spaces and VecEnvWrapper using MultiInputPolicy.
    """
    use_discrete_actions = False  # sb3_stabq: SAC, TD3, DDPG
    channels_order = {"vec": None, "img": "last" if channel_last else "first"}
    env = DummyVecEnv(
        [lambda: SimpleMultiObsEnv(random_start=True, discrete_actions=use_discrete_actions, channel_last=channel_last)]
    )

    env = VecFrameStack(env, n_stack=3, channels_order=channels_order)

    kwargs = {}
    n_steps = 128

    # sb3_stabq: the off-policy branch
    # Avoid memory error when using replay buffer
    # Reduce the size of the features and make learning faster
    kwargs = dict(
        buffer_size=64,
        policy_kwargs=dict(
            net_arch=[8],
            features_extractor_kwargs=dict(cnn_output_dim=8),
        ),
        train_freq=8,
        gradient_steps=1,
        learning_starts=SB3_LEARNING_STARTS,  # sb3_stabq
    )

    model = model_class("MultiInputPolicy", env, gamma=0.5, seed=1, **kwargs)

    model.learn(total_timesteps=n_steps)

    evaluate_policy(model, env, n_eval_episodes=5, warn=False)


# sb3_stabq: [PPO, A2C, DQN, DDPG, SAC, TD3] -> TD2GN, SACLite (the observation handling is shared by all
# our algorithms; test_consistency and test_her.py run them all on Dict observations)
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
def test_vec_normalize(model_class):
    """
    Additional tests for PPO/A2C/SAC/DDPG/TD3/DQN to check observation space support
    for GoalEnv and VecNormalize using MultiInputPolicy.
    """
    env = DummyVecEnv([lambda: gym.wrappers.TimeLimit(DummyDictEnv(use_discrete_actions=False), 100)])  # sb3_stabq
    env = VecNormalize(env, norm_obs_keys=["vec"])

    kwargs = {}
    n_steps = 128

    # sb3_stabq: the off-policy branch
    # Avoid memory error when using replay buffer
    # Reduce the size of the features and make learning faster
    kwargs = dict(
        buffer_size=100,
        policy_kwargs=dict(
            net_arch=[16],
            features_extractor_kwargs=dict(cnn_output_dim=16),
        ),
        train_freq=8,
        gradient_steps=1,
        learning_starts=SB3_LEARNING_STARTS,  # sb3_stabq
    )

    model = model_class("MultiInputPolicy", env, gamma=0.5, seed=1, **kwargs)

    model.learn(total_timesteps=n_steps)

    evaluate_policy(model, env, n_eval_episodes=5, warn=False)


# sb3_stabq: PPO -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_dict_nested(model_class):
    """
    Make sure we throw an appropriate error with nested Dict observation spaces
    """
    # Test without manual wrapping to vec-env
    env = DummyDictEnv(nested_dict_obs=True)

    with pytest.raises(NotImplementedError):
        _ = model_class("MultiInputPolicy", env, seed=1)

    # Test with manual vec-env wrapping

    with pytest.raises(NotImplementedError):
        env = DummyVecEnv([lambda: DummyDictEnv(nested_dict_obs=True)])


def test_vec_normalize_image():
    env = VecNormalize(DummyVecEnv([lambda: DummyDictEnv()]), norm_obs_keys=["img"])
    assert env.observation_space.spaces["img"].dtype == np.float32
    assert (env.observation_space.spaces["img"].low == -env.clip_obs).all()
    assert (env.observation_space.spaces["img"].high == env.clip_obs).all()
