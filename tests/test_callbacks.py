import gymnasium as gym
import numpy as np
import pandas
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.logger import configure

from sb3_stabq import TD2GN
from sb3_stabq.infra.callbacks import QOverestimationCallback, discounted_return


class ConstantRewardEnv(gym.Env):
    """Reward 1 at every step, 5-step episodes: the discounted return from s0 is sum_{t<5} gamma^t."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Box(-2.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return self.np_random.uniform(-1, 1, 2).astype(np.float32), {}

    def step(self, action):
        self._t += 1
        return self.np_random.uniform(-1, 1, 2).astype(np.float32), 1.0, self._t >= 5, False, {}


gym.register("ConstantReward-v0", ConstantRewardEnv)


def test_discounted_return_formula():
    assert discounted_return(np.array([1.0, 2.0, 3.0]), 0.5) == pytest.approx(1.0 + 2.0 * 0.5 + 3.0 * 0.25)


@pytest.mark.parametrize("algo", [TD2GN, TD3])
def test_logs_q_minus_monte_carlo_return(tmp_path, algo):
    model = algo("MlpPolicy", "ConstantReward-v0", learning_starts=20, gamma=0.9, seed=0)
    callback = QOverestimationCallback(eval_freq=25, n_eval_episodes=2, log_path=str(tmp_path))
    model.set_logger(configure(str(tmp_path / "log"), ["csv"]))
    model.learn(50, callback=callback)
    data = np.load(tmp_path / "q_overestimation.npz")
    assert data["timesteps"].tolist() == [25, 50]
    assert data["q_start"].shape == data["mc_return"].shape == (2, 2)
    np.testing.assert_allclose(data["mc_return"], sum(0.9**t for t in range(5)))
    # After training, evaluate once more and recompute Q(s0, a0) by hand: the critic ensemble's mean at the first
    # observation of the seeded episode and the deterministic action, scaled to [-1, 1].
    callback.evaluate()
    data = np.load(tmp_path / "q_overestimation.npz")
    env = gym.make("ConstantReward-v0")
    obs, _ = env.reset(seed=callback.seed + 1)
    action = model.policy.scale_action(model.predict(obs, deterministic=True)[0])
    with th.no_grad():
        q = model.critic(th.as_tensor(obs[None]), th.as_tensor(action[None]))
    expected = th.stack(q).mean() if isinstance(q, tuple) else q.mean()
    assert data["q_start"][-1, 1] == pytest.approx(float(expected), rel=1e-5)
    logged = pandas.read_csv(tmp_path / "log" / "progress.csv").dropna(subset=["eval/q_overestimation"])
    first = data["q_start"][0].mean() - data["mc_return"][0].mean()
    assert logged["eval/q_overestimation"].iloc[0] == pytest.approx(first, rel=1e-5)


def test_rejects_bad_frequency():
    with pytest.raises(ValueError, match="eval_freq"):
        QOverestimationCallback(eval_freq=0)


def test_evaluation_env_gets_the_zoo_style_wrapper(tmp_path):
    model = TD2GN("MlpPolicy", "ConstantReward-v0", learning_starts=10, gamma=0.9, seed=0)
    wrapper = [{"gymnasium.wrappers.TimeLimit": {"max_episode_steps": 3}}]  # the format of the zoo's env_wrapper
    model.learn(20, callback=QOverestimationCallback(eval_freq=20, env_wrapper=wrapper, log_path=str(tmp_path)))
    np.testing.assert_allclose(np.load(tmp_path / "q_overestimation.npz")["mc_return"], [[1 + 0.9 + 0.81]])
