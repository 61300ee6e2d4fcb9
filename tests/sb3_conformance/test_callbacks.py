# Adapted from stable-baselines3 2.9.2, tests/test_callbacks.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-stable-baselines3 in this folder.
# Changes: our algorithms (see algos.py) stand in for SAC / TD3 / DDPG, and for A2C / PPO / DQN in the
# tests of callbacks that every algorithm shares (on Pendulum, or a Box-action env, instead of a discrete
# one); the on-policy multi-env part of test_callbacks is left out; SB3's TD3/SAC default learning_starts=100
# (ours is 10_000) is passed where SB3 relies on it. Every change is commented with "sb3_stabq:".
import os
import shutil

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CallbackList,
    CheckpointCallback,
    EvalCallback,
    EveryNTimesteps,
    LogEveryNTimesteps,
    StopTrainingOnMaxEpisodes,
    StopTrainingOnNoModelImprovement,
    StopTrainingOnRewardThreshold,
)
from stable_baselines3.common.envs import BitFlippingEnv, IdentityEnvBox
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from .algos import ALL_ALGOS, REPRESENTATIVE_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance

SB3_LEARNING_STARTS = 100  # sb3_stabq: SAC/TD3's default (ours is 10_000)


def select_env(model_class) -> str:
    # sb3_stabq: no DQN
    return "Pendulum-v1"


# sb3_stabq: [A2C, PPO, SAC, TD3, DQN, DDPG] -> our algorithms
@pytest.mark.parametrize("model_class", ALL_ALGOS)
def test_callbacks(tmp_path, model_class):
    log_folder = tmp_path / "logs/callbacks/"

    # DQN only support discrete actions
    env_id = select_env(model_class)
    # Create RL model
    # Small network for fast test
    kwargs = {}
    # sb3_stabq: the off-policy branch
    kwargs = dict(train_freq=8, learning_starts=80)

    model = model_class("MlpPolicy", env_id, policy_kwargs=dict(net_arch=[8]), **kwargs)

    checkpoint_callback = CheckpointCallback(save_freq=512, save_path=log_folder)

    eval_env = gym.make(env_id)
    # Stop training if the performance is good enough
    callback_on_best = StopTrainingOnRewardThreshold(reward_threshold=-1200, verbose=1)

    # Stop training if there is no model improvement after 2 evaluations
    callback_no_model_improvement = StopTrainingOnNoModelImprovement(max_no_improvement_evals=2, min_evals=1, verbose=1)

    eval_callback = EvalCallback(
        eval_env,
        callback_on_new_best=callback_on_best,
        callback_after_eval=callback_no_model_improvement,
        best_model_save_path=log_folder,
        log_path=log_folder,
        eval_freq=32,
        warn=False,
    )
    # Equivalent to the `checkpoint_callback`
    # but here in an event-driven manner
    checkpoint_on_event = CheckpointCallback(save_freq=1, save_path=log_folder, name_prefix="event")

    event_callback = EveryNTimesteps(n_steps=128, callback=checkpoint_on_event)
    log_callback = LogEveryNTimesteps(n_steps=64)

    # Stop training if max number of episodes is reached
    callback_max_episodes = StopTrainingOnMaxEpisodes(max_episodes=100, verbose=1)

    callback = CallbackList([checkpoint_callback, eval_callback, event_callback, log_callback, callback_max_episodes])
    model.learn(128, callback=callback)

    # Check access to local variables
    assert model.env.observation_space.contains(callback.locals["new_obs"][0])
    # Check that the child callback was called
    assert checkpoint_callback.locals["new_obs"] is callback.locals["new_obs"]
    assert event_callback.locals["new_obs"] is callback.locals["new_obs"]
    assert checkpoint_on_event.locals["new_obs"] is callback.locals["new_obs"]
    # Check that internal callback counters match models' counters
    assert event_callback.num_timesteps == model.num_timesteps
    assert event_callback.n_calls == model.num_timesteps

    model.learn(128, callback=None)
    # Transform callback into a callback list automatically and use progress bar
    model.learn(128, callback=[checkpoint_callback, eval_callback], progress_bar=True)
    # Automatic wrapping, old way of doing callbacks
    model.learn(128, callback=lambda _locals, _globals: True)

    # sb3_stabq: the A2C/PPO-only part (StopTrainingOnMaxEpisodes with several envs) is left out

    if os.path.exists(log_folder):
        shutil.rmtree(log_folder)


# sb3_stabq: A2C on the discrete IdentityEnv -> TD2GN, SACLite on IdentityEnvBox. A2C learns IdentityEnv
# perfectly in 300 steps (mean reward 100); on the Box version the check is that the evaluation ran.
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
def test_eval_callback_vec_env(model_class):
    # tests that eval callback does not crash when given a vector
    n_eval_envs = 3
    train_env = IdentityEnvBox()
    eval_env = DummyVecEnv([lambda: IdentityEnvBox()] * n_eval_envs)
    # sb3_stabq: A2C's default network and SAC/TD3's default learning_starts
    model = model_class(
        "MlpPolicy", train_env, seed=0, learning_starts=SB3_LEARNING_STARTS, policy_kwargs=dict(net_arch=[64, 64])
    )

    eval_callback = EvalCallback(
        eval_env,
        eval_freq=100,
        warn=False,
    )
    model.learn(300, callback=eval_callback)
    assert eval_callback.n_calls == 300
    assert np.isfinite(eval_callback.last_mean_reward)


class AlwaysFailCallback(BaseCallback):
    def __init__(self, *args, callback_false_value, **kwargs):
        super().__init__(*args, **kwargs)
        self.callback_false_value = callback_false_value

    def _on_step(self) -> bool:
        return self.callback_false_value


# sb3_stabq: A2C left out, SAC -> our algorithms
@pytest.mark.parametrize(
    "model_class,model_kwargs",
    [
        (
            model_class,
            dict(
                learning_starts=1,
                buffer_size=1,
                batch_size=1,
            ),
        )
        for model_class in ALL_ALGOS
    ],
)
@pytest.mark.parametrize("callback_false_value", [False, np.bool_(0), th.tensor(0, dtype=th.bool)])
def test_callbacks_can_cancel_runs(model_class, model_kwargs, callback_false_value):
    assert not callback_false_value  # Sanity check to ensure parametrized values are valid
    env_id = select_env(model_class)
    model = model_class("MlpPolicy", env_id, **model_kwargs, policy_kwargs=dict(net_arch=[2]))
    alwaysfailcallback = AlwaysFailCallback(callback_false_value=callback_false_value)
    model.learn(10, callback=alwaysfailcallback)

    assert alwaysfailcallback.n_calls == 1


# sb3_stabq: DQN on the discrete BitFlippingEnv -> TD2GN, SACLite on its continuous version
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
def test_eval_success_logging(tmp_path, model_class):
    n_bits = 2
    n_envs = 2
    env = BitFlippingEnv(n_bits=n_bits, continuous=True)
    eval_env = DummyVecEnv([lambda: BitFlippingEnv(n_bits=n_bits, continuous=True)] * n_envs)
    eval_callback = EvalCallback(
        eval_env,
        eval_freq=250,
        log_path=tmp_path,
        warn=False,
    )
    model = model_class(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        learning_starts=100,
        seed=0,
        policy_kwargs=dict(net_arch=[64, 64]),  # sb3_stabq: DQN's default network
    )
    model.learn(500, callback=eval_callback)
    assert len(eval_callback._is_success_buffer) > 0
    # More than 50% success rate
    assert np.mean(eval_callback._is_success_buffer) > 0.5


# sb3_stabq: DQN (CartPole) -> TD2GN, SACLite (Pendulum)
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
def test_eval_callback_logs_are_written_with_the_correct_timestep(tmp_path, model_class):
    # Skip if no tensorboard installed
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    env_id = select_env(model_class)
    model = model_class(
        "MlpPolicy",
        env_id,
        policy_kwargs=dict(net_arch=[32]),
        tensorboard_log=tmp_path,
        verbose=1,
        seed=1,
        learning_starts=SB3_LEARNING_STARTS,  # sb3_stabq
    )

    eval_env = gym.make(env_id)
    eval_freq = 101
    eval_callback = EvalCallback(eval_env, eval_freq=eval_freq, warn=False)
    model.learn(500, callback=eval_callback)

    acc = EventAccumulator(str(tmp_path / f"{model_class.__name__}_1"))
    acc.Reload()
    for event in acc.scalars.Items("eval/mean_reward"):
        assert event.step % eval_freq == 0


# sb3_stabq: A2C (CartPole) -> TD2GN, SACLite (Pendulum)
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
def test_eval_friendly_error(model_class):
    # tests that eval callback does not crash when given a vector
    train_env = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    eval_env = DummyVecEnv([lambda: gym.make("Pendulum-v1")])
    eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
    _ = train_env.reset()
    original_obs = train_env.get_original_obs()
    model = model_class("MlpPolicy", train_env, learning_starts=SB3_LEARNING_STARTS, seed=0)  # sb3_stabq

    eval_callback = EvalCallback(
        eval_env,
        eval_freq=100,
        warn=False,
    )
    model.learn(100, callback=eval_callback)

    # Check synchronization
    assert np.allclose(train_env.normalize_obs(original_obs), eval_env.normalize_obs(original_obs))

    wrong_eval_env = gym.make("Pendulum-v1")
    eval_callback = EvalCallback(
        wrong_eval_env,
        eval_freq=100,
        warn=False,
    )

    with pytest.warns(Warning), pytest.raises(AssertionError):
        model.learn(100, callback=eval_callback)


# sb3_stabq: DQN (CartPole) -> TD2GN, SACLite (Pendulum)
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
def test_checkpoint_additional_info(tmp_path, model_class):
    # tests if the replay buffer and the VecNormalize stats are saved with every checkpoint
    dummy_vec_env = DummyVecEnv([lambda: gym.make("Pendulum-v1")])
    env = VecNormalize(dummy_vec_env)

    checkpoint_dir = tmp_path / "checkpoints"
    checkpoint_callback = CheckpointCallback(
        save_freq=200,
        save_path=checkpoint_dir,
        save_replay_buffer=True,
        save_vecnormalize=True,
        verbose=2,
    )

    model = model_class("MlpPolicy", env, learning_starts=100, buffer_size=500, seed=0)
    model.learn(200, callback=checkpoint_callback)

    assert os.path.exists(checkpoint_dir / "rl_model_200_steps.zip")
    assert os.path.exists(checkpoint_dir / "rl_model_replay_buffer_200_steps.pkl")
    assert os.path.exists(checkpoint_dir / "rl_model_vecnormalize_200_steps.pkl")
    # Check that checkpoints can be properly loaded
    model = model_class.load(checkpoint_dir / "rl_model_200_steps.zip")
    model.load_replay_buffer(checkpoint_dir / "rl_model_replay_buffer_200_steps.pkl")
    VecNormalize.load(checkpoint_dir / "rl_model_vecnormalize_200_steps.pkl", dummy_vec_env)


# sb3_stabq: PPO -> TD2GN, SACLite
@pytest.mark.parametrize("model_class", REPRESENTATIVE_ALGOS)
def test_eval_callback_chaining(tmp_path, model_class):
    class DummyCallback(BaseCallback):
        def _on_step(self):
            # Check that the parent callback is an EvalCallback
            assert isinstance(self.parent, EvalCallback)
            assert hasattr(self.parent, "best_mean_reward")
            return True

    stop_on_threshold_callback = StopTrainingOnRewardThreshold(reward_threshold=-200, verbose=1)

    eval_callback = EvalCallback(
        gym.make("Pendulum-v1"),
        best_model_save_path=tmp_path,
        log_path=tmp_path,
        eval_freq=32,
        deterministic=True,
        render=False,
        callback_on_new_best=CallbackList([DummyCallback(), stop_on_threshold_callback]),
        callback_after_eval=CallbackList([DummyCallback()]),
        warn=False,
    )

    model = model_class("MlpPolicy", "Pendulum-v1", learning_starts=SB3_LEARNING_STARTS)  # sb3_stabq
    model.learn(64, callback=eval_callback)
