"""Residual actors (thesis 2.2): ``actor_arch="residual"`` for TD2GN's deterministic and SACLite's Gaussian actor."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_stabq import TD2GN, SACLite
from sb3_stabq.networks.ensemble import EnsembleLinear, EnsembleMLP, EnsembleResidualBlock, ResidualMLP

SMALL_BLOCKS = {"actor_arch": "residual", "n_blocks": 2, "residual_widths": (64, 32)}


def test_residual_actor_has_the_thesis_widths_and_blocks():
    model = TD2GN("MlpPolicy", "Pendulum-v1", policy_kwargs={"actor_arch": "residual", "n_blocks": 2})
    latent = model.actor.latent
    assert isinstance(latent, ResidualMLP)
    linears = [m for m in latent.modules() if isinstance(m, EnsembleLinear)]
    shapes = [(m.in_features, m.out_features) for m in linears]
    assert shapes == [(3, 1024), (1024, 2048), (2048, 1024), (1024, 2048), (2048, 1024)]
    assert sum(isinstance(m, EnsembleResidualBlock) for m in latent.modules()) == 2
    assert model.actor.mu.in_features == 1024
    assert model.actor(th.zeros(5, 3)).shape == (5, 1)
    assert isinstance(model.critic.q_net, EnsembleMLP)  # the critic keeps its own architecture (mlp)


def test_residual_block_adds_its_input():
    # without normalization, so that a bias on the branch's last layer reaches its output unchanged
    actor = SACLite("MlpPolicy", "Pendulum-v1", policy_kwargs={**SMALL_BLOCKS, "actor_norm": None}).actor
    block = next(m for m in actor.latent.modules() if isinstance(m, EnsembleResidualBlock))
    last = [m for m in block.branch if isinstance(m, EnsembleLinear)][-1]
    x = th.randn(1, 7, 32)
    with th.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    assert th.equal(block(x), x)  # the branch outputs relu(0) = 0: only the skip connection is left
    with th.no_grad():
        last.bias.fill_(1.0)
    assert th.allclose(block(x), x + 1.0)


@pytest.mark.parametrize("algo", [TD2GN, SACLite])
def test_residual_actor_saves_and_loads(algo, tmp_path):
    model = algo("MlpPolicy", "Pendulum-v1", learning_starts=20, batch_size=16, policy_kwargs=SMALL_BLOCKS, seed=0)
    model.learn(40)
    obs = np.random.default_rng(0).uniform(-1, 1, (6, 3)).astype(np.float32)
    actions, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model")
    loaded = algo.load(tmp_path / "model")
    assert loaded.actor.actor_arch == "residual" and loaded.actor.residual_widths == (64, 32)
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], actions, atol=1e-6)


@pytest.mark.parametrize("policy", ["CNFPolicy", "VQLPolicy"])
def test_flow_and_variational_actors_say_how_they_scale(policy):
    with pytest.raises(ValueError, match="actor_arch='residual' is for the deterministic and squashed-Gaussian"):
        SACLite(policy, "Pendulum-v1", policy_kwargs={"actor_arch": "residual"})


def test_unknown_actor_arch_is_rejected():
    with pytest.raises(ValueError, match="actor_arch='wide' is unknown"):
        TD2GN("MlpPolicy", "Pendulum-v1", policy_kwargs={"actor_arch": "wide"})


@pytest.mark.learning
def test_td2gn_with_a_residual_actor_learns_pendulum():
    env = gym.make("Pendulum-v1")
    model = TD2GN(  # compiled, as the learning checks of tests/test_learning.py
        "MlpPolicy",
        env,
        learning_starts=1000,
        seed=0,
        compile_update=True,
        policy_kwargs={**SMALL_BLOCKS, "residual_widths": (256, 128)},
    )
    model.learn(5000)  # `pytest -m learning -rP`: -126.4 (a GroupNorm actor, the default; -122.0 without)
    mean_return, _ = evaluate_policy(model, env, n_eval_episodes=5)
    print(f"TD2GN with a residual actor: mean return {mean_return:.1f} after 5000 steps")
    assert mean_return > -700  # a random policy scores about -1200
