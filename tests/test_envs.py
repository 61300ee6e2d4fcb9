import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sb3_stabq  # noqa: F401  (registers the environments)
from sb3_stabq.envs import NAVIGATION_DIMENSIONS, FlattenFloat32Observation, NavigationEnv


def test_navigation_reward_on_known_numbers():
    env = NavigationEnv(n=2)
    env.reset(seed=0)
    env.unwrapped._position = np.array([3.0, 4.0])  # ||s|| = 5
    obs, reward, terminated, truncated, _ = env.step(np.array([-1.0, -1.0]))  # s' = (2, 3)
    assert reward == pytest.approx((5.0 - np.sqrt(13.0)) / np.sqrt(2.0))
    np.testing.assert_allclose(obs, [2.0, 3.0])
    assert not terminated and not truncated


def test_navigation_clips_actions_to_the_box():
    env = NavigationEnv(n=1)
    env.reset(seed=0)
    env.unwrapped._position = np.array([0.0])
    obs, reward, *_ = env.step(np.array([5.0]))
    assert obs[0] == pytest.approx(1.0) and reward == pytest.approx(-1.0)


def test_navigation_truncates_at_1000_steps_and_never_terminates():
    env = gym.make("Navigation10D-v0")
    env.reset(seed=1)
    for step in range(1, 1001):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated
        assert truncated == (step == 1000)


def test_navigation_same_seed_same_episode():
    def episode(seed):
        env = gym.make("Navigation5D-v0")
        observations = [env.reset(seed=seed)[0]]
        actions = np.random.default_rng(0).uniform(-1, 1, (50, 5))
        observations += [env.step(action)[0] for action in actions]
        return np.array(observations)

    np.testing.assert_array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3), episode(4))


@pytest.mark.parametrize("n", [1, 50])
def test_navigation_passes_gymnasium_check_env(n):
    check_env(gym.make(f"Navigation{n}D-v0").unwrapped)


def test_navigation_is_registered_for_the_thesis_dimensions():
    for n in NAVIGATION_DIMENSIONS:
        assert gym.make(f"Navigation{n}D-v0").observation_space.shape == (n,)
    assert {2, 10, 50} <= set(NAVIGATION_DIMENSIONS)


def test_bad_navigation_dimension_is_rejected():
    with pytest.raises(ValueError, match="n >= 1"):
        NavigationEnv(0)


def test_dmc_observations_flattened_to_float32():
    pytest.importorskip("shimmy")
    from sb3_stabq.envs import register_optional_envs

    register_optional_envs()
    env = FlattenFloat32Observation(gym.make("dm_control/cartpole-balance-v0"))
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape == (5,)
    assert env.observation_space.contains(obs)
