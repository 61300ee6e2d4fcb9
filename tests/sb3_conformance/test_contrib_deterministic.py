# Adapted from sb3-contrib 2.9.2, tests/test_deterministic.py.
# Copyright (c) 2020 Stable-Baselines Team. MIT licence: see LICENSE-sb3-contrib in this folder.
# Changes: our algorithms (see algos.py) stand in for TQC; ARS, QRDQN and RecurrentPPO are left out. Every
# change is commented with "sb3_stabq:".
import numpy as np
import pytest
from stable_baselines3.common.noise import NormalActionNoise

from .algos import ALL_ALGOS

# sb3_stabq: SB3's and sb3-contrib's own tests with our algorithms: the conformance tier
pytestmark = pytest.mark.conformance

N_STEPS_TRAINING = 256
SEED = 0


# sb3_stabq: [ARS, QRDQN, TQC, ARS_MULTI, RecurrentPPO] -> our algorithms
@pytest.mark.parametrize("algo", ALL_ALGOS)
def test_deterministic_training_common(algo):
    results = [[], []]
    rewards = [[], []]
    # Smaller network
    kwargs = {"policy_kwargs": dict(net_arch=[16]), "learning_rate": 1e-3}
    env_id = "Pendulum-v1"

    # sb3_stabq: the TQC branch
    kwargs.update(
        {
            "action_noise": NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
            "learning_starts": 100,
            "train_freq": 4,
        }
    )
    policy_str = "MlpPolicy"
    for i in range(2):
        model = algo(policy_str, env_id, seed=SEED, **kwargs)

        learn_kwargs = {"total_timesteps": N_STEPS_TRAINING}

        model.learn(**learn_kwargs)
        env = model.get_env()
        obs = env.reset()
        states = None
        episode_start = None
        for _ in range(100):
            action, states = model.predict(obs, state=states, episode_start=episode_start, deterministic=False)
            obs, reward, episode_start, _ = env.step(action)
            results[i].append(action)
            rewards[i].append(reward)
    assert sum(results[0]) == sum(results[1]), results
    assert sum(rewards[0]) == sum(rewards[1]), rewards
