"""``asymmetry="auto"``: alpha moves against a critic's known bias, in both directions; the returns it calibrates
against are right on known numbers; alpha is saved and loaded; the compiled update reads it without recompiling."""

import json
import math
import subprocess
import sys
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure

from sb3_stabq import AQL, TD2GN, SACLite
from sb3_stabq.update import asymmetry as auto
from sb3_stabq.update.asymmetry import asymmetry_step, monte_carlo_returns, parse_asymmetry, relative_q_bias


@pytest.mark.parametrize(
    ("value", "expected"), [(0.7, (0.7, False)), ("auto", (0.5, True)), ("auto_0.6", (0.6, True)), ("auto_.3", (0.3, True))]
)
def test_asymmetry_values(value, expected):
    assert parse_asymmetry(value) == expected


@pytest.mark.parametrize(
    ("value", "message"),
    [("auto_1.5", "initial alpha"), ("auto_0", "initial alpha"), ("autox", "'auto'"), ("0.5", "'auto'"), (1.5, r"\(0, 1\)")],
)
def test_bad_asymmetry_says_what_to_pass(value, message):
    with pytest.raises(ValueError, match=message):
        TD2GN("MlpPolicy", "Pendulum-v1", asymmetry=value)


def test_saclite_refuses_auto():
    with pytest.raises(ValueError, match="entropy bonus"):
        SACLite("MlpPolicy", "Pendulum-v1", asymmetry="auto")


def test_monte_carlo_returns_on_known_numbers():
    """Two environments: one terminates at t=3 and is truncated at t=8 (tail value 100), the other never ends."""
    rewards, dones, timeouts, tails = (np.zeros((10, 2)) for _ in range(4))
    rewards[:, 0] = 1.0
    rewards[:, 1] = 5.0
    dones[3, 0] = dones[8, 0] = timeouts[8, 0] = 1.0
    tails[8, 0] = 100.0
    returns, eligible = monte_carlo_returns(rewards, dones, timeouts, tails, gamma=0.5, horizon=3)
    assert returns[:4, 0].tolist() == [1.875, 1.75, 1.5, 1.0]  # terminated: 1 + 0.5 + 0.25 + ...
    assert returns[8, 0] == 1 + 0.5 * 100 and returns[7, 0] == 1 + 0.5 * 51  # truncated: the tail bootstraps
    # every step of the terminated episode; of the truncated one (t = 4..8) those with >= 3 steps left; not t = 9
    assert eligible[:, 0].tolist() == [True] * 7 + [False] * 3
    assert not eligible[:, 1].any()  # an episode that has not ended has no return yet


def test_the_rule_moves_alpha_with_the_bias_and_keeps_it_inside():
    assert relative_q_bias(th.tensor([3.0, 5.0]), th.tensor([2.0, 2.0])) == pytest.approx(1.0)  # mean(1, 3) / 2
    assert asymmetry_step(0.5, 0.3) > 0.5 > asymmetry_step(0.5, -0.3)  # over-estimation raises alpha
    assert asymmetry_step(0.5, 50.0) == asymmetry_step(0.5, 1.0)  # the step is clipped
    # a bias that persists holds logit(alpha) LEARNING_RATE / LEAK (one unit) above the initial alpha's ...
    for initial in (0.5, 0.7):
        alpha = initial
        for _ in range(300):
            alpha = asymmetry_step(alpha, 1.0, initial)
        expected = 1.0 / (1.0 + math.exp(-(math.log(initial / (1 - initial)) + auto.LEARNING_RATE / auto.LEAK)))
        assert alpha == pytest.approx(expected)
        # ... and when it goes away, alpha comes back: 1 - LEAK of the excursion is left after each adjustment
        excursion = math.log(alpha / (1 - alpha)) - math.log(initial / (1 - initial))
        after = asymmetry_step(alpha, 0.0, initial)
        assert math.log(after / (1 - after)) - math.log(initial / (1 - initial)) == pytest.approx((1 - auto.LEAK) * excursion)
        for _ in range(60):
            after = asymmetry_step(after, 0.0, initial)
        assert after == pytest.approx(initial, abs=1e-3)
    assert asymmetry_step(auto.ALPHA_MIN, -1.0, auto.ALPHA_MIN) == auto.ALPHA_MIN
    assert asymmetry_step(auto.ALPHA_MAX, 1.0, auto.ALPHA_MAX) == auto.ALPHA_MAX


def _biased_model(shift, n_envs=1, **kwargs):
    """TD2GN whose critics (and target critics) start ``shift`` away from zero: a known bias. One gradient step of
    64 rows per 4 environment steps keeps the tests below short."""
    env = make_vec_env("Pendulum-v1", n_envs=n_envs, seed=0)
    model = TD2GN(
        "MlpPolicy", env, asymmetry="auto", learning_starts=500, train_freq=4, batch_size=64, seed=0,
        compile_update=False, policy_kwargs={"net_arch": [64, 64]}, **kwargs,
    )  # fmt: skip
    with th.no_grad():
        model.critic.q_net.head.bias.add_(shift)
        model.critic_target.load_state_dict(model.critic.state_dict())
    return model


class _AlphaChanges(BaseCallback):
    """Records (alpha, bias) at every adjustment."""

    def __init__(self):
        super().__init__()
        self.changes = []

    def _on_step(self):
        alpha = float(self.model.asymmetry_tensor)
        if alpha != (self.changes[-1][0] if self.changes else 0.5):
            self.changes.append((alpha, self.model._q_bias))
        return True


@pytest.mark.parametrize(("shift", "direction"), [(1000.0, 1), (-3000.0, -1)])
def test_alpha_moves_the_right_way_against_a_known_bias(shift, direction):
    """Pendulum's discounted returns lie in about [-800, 0]: a critic started at +1000 over-estimates them, one at
    -3000 under-estimates them. In 4.5k steps (adjustments at 2.5k, 3.5k, 4.5k) alpha moves up, resp. down, each time."""
    model = _biased_model(shift)
    changes = _AlphaChanges()
    model.learn(4501, callback=changes)
    alphas = [alpha for alpha, _ in changes.changes]
    assert len(alphas) == 3, changes.changes
    assert all(np.sign(bias) == direction for _, bias in changes.changes)
    assert all(direction * (b - a) > 0 for a, b in zip([0.5, *alphas], alphas, strict=False))
    assert model.logger.name_to_value["train/asymmetry"] == pytest.approx(alphas[-1])


def test_several_environments_and_save_load_keep_alpha(tmp_path):
    model = _biased_model(1000.0, n_envs=2)
    model.learn(2600)  # 1300 steps of each environment; the first adjustment at 2500
    alpha = float(model.asymmetry_tensor)
    assert alpha > 0.5 and np.isfinite(model._q_bias)
    model.save(tmp_path / "model.zip")
    loaded = TD2GN.load(tmp_path / "model.zip", env=make_vec_env("Pendulum-v1", n_envs=2, seed=1))
    assert loaded.asymmetry == "auto" and float(loaded.asymmetry_tensor) == alpha
    assert loaded._next_asymmetry_update == model._next_asymmetry_update
    loaded.learn(200, reset_num_timesteps=False)  # continues from its alpha, not from 0.5
    assert float(loaded.asymmetry_tensor) == alpha


@pytest.mark.compile
def test_compiled_update_reads_alpha_without_recompiling():
    """The compiled and the eager update give the same critic loss at each alpha, and changing alpha between
    updates does not recompile (dynamo would raise on a recompilation)."""
    models = [
        AQL("MlpPolicy", gym.make("Pendulum-v1"), asymmetry="auto", learning_starts=1000, batch_size=32, seed=0,
            compile_update=flag, policy_kwargs={"net_arch": [32, 32]})
        for flag in (False, True)
    ]  # fmt: skip
    for model in models:
        model.learn(100)  # collection only: the same transitions in both buffers
        model.set_logger(configure(None, []))
    batch = models[0].replay_buffer.sample(32)
    th._dynamo.reset()
    with th._dynamo.config.patch(error_on_recompile=True):
        for alpha in (0.5, 0.9, 0.1):
            losses = []
            for model in models:
                model.replay_buffer.sample = lambda *args, **kwargs: batch
                model.asymmetry_tensor.fill_(alpha)
                model._next_asymmetry_update = 10**9  # no adjustment: alpha stays as set
                th.manual_seed(int(alpha * 10))  # the same target-policy noise
                model.train(gradient_steps=1, batch_size=32)
                losses.append(model.logger.name_to_value["train/critic_loss"])
            assert losses[1] == pytest.approx(losses[0], rel=1e-4), alpha


@pytest.mark.integration
def test_the_zoo_accepts_asymmetry_auto(tmp_path):
    command = [
        sys.executable, "-m", "sb3_stabq.zoo", "train", "--algo", "aql", "--env", "Pendulum-v1", "-n", "300",
        "-f", str(tmp_path), "-params", "asymmetry:'auto'", "learning_starts:100", "--eval-freq", "-1",
    ]  # fmt: skip
    finished = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert finished.returncode == 0, finished.stderr[-2000:]
    config = (tmp_path / "aql" / "Pendulum-v1_1" / "Pendulum-v1" / "config.yml").read_text()
    assert "- - asymmetry\n    - auto\n" in config, config
    with zipfile.ZipFile(tmp_path / "aql" / "Pendulum-v1_1" / "Pendulum-v1.zip") as archive:
        assert json.loads(archive.read("data"))["asymmetry"] == "auto"
