"""Behaving like SB3's TD3/SAC where a user would notice (issue 11): widths, CnnPolicy, shared features
extractor, load with the construction kwargs, BatchNorm statistics of the target, tau=0, cross-class loads."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.envs import FakeImageEnv
from stable_baselines3.common.torch_layers import FlattenExtractor, NatureCNN

from sb3_stabq import AQL, TD2GN, SACLite
from sb3_stabq.networks.layers import FeatureGroupNorm

FAST = dict(learning_starts=20, batch_size=16, buffer_size=500)
ALGORITHMS = {
    "td2gn": (TD2GN, {}),
    "aql": (AQL, {"asymmetry": 0.6}),
    "saclite": (SACLite, {}),
}


def _q_spread_and_action_gradient(model, net_arch_obs=16):
    """Std over a batch of Q(s, a) and the mean |dQ/da|, on random observations and actions."""
    obs = th.randn(64, model.observation_space.shape[0])
    actions = th.rand(64, model.action_space.shape[0], requires_grad=True)
    q = model.critic(obs, actions)
    q.sum().backward()
    return q.detach().std().item(), actions.grad.abs().mean().item()


@pytest.mark.parametrize("net_arch", [[8], [12], [16], [8, 8], [400, 300]])
def test_any_net_arch_builds_a_critic_that_depends_on_its_input(net_arch):
    model = TD2GN("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=net_arch), **FAST)
    norms = [m for m in model.critic.modules() if isinstance(m, FeatureGroupNorm)]
    assert [n.width for n in norms] == net_arch
    assert all(n.width // n.n_groups >= 2 for n in norms)
    spread, gradient = _q_spread_and_action_gradient(model)
    assert spread > 1e-4 and gradient > 1e-6  # width 16 with 16 groups gave exactly 0 for both
    model.learn(60)


def test_load_accepts_the_policy_kwargs_the_model_was_built_with(tmp_path):
    for name, (algo, kwargs) in ALGORITHMS.items():
        policy_kwargs = dict(net_arch=[32, 32])
        model = algo("MlpPolicy", "Pendulum-v1", policy_kwargs=policy_kwargs, **kwargs, **FAST)
        assert model.policy_kwargs == policy_kwargs, name
        model.save(tmp_path / name)
        loaded = algo.load(tmp_path / name, policy_kwargs=policy_kwargs)
        assert loaded.policy_kwargs == policy_kwargs
        assert loaded.critic.n_critics == (1 if name == "aql" else 2)


def test_loading_a_file_with_the_wrong_class_names_the_right_one(tmp_path):
    TD2GN("MlpPolicy", "Pendulum-v1", **FAST).save(tmp_path / "td2gn")
    with pytest.raises(ValueError, match=r"saved by TD2GN, which AQL cannot load: load it with TD2GN.load"):
        AQL.load(tmp_path / "td2gn")
    AQL("MlpPolicy", "Pendulum-v1", asymmetry=0.6, **FAST).save(tmp_path / "aql")
    with pytest.raises(ValueError, match=r"saved by AQL, which TD2GN cannot load: load it with AQL.load"):
        TD2GN.load(tmp_path / "aql")
    with pytest.raises(ValueError, match=r"saved by AQL, which SACLite cannot load"):
        SACLite.load(tmp_path / "aql")
    assert AQL.load(tmp_path / "aql").asymmetry == 0.6

    class MyTD2GN(TD2GN):
        """A user's subclass loads the files of the algorithm it derives from."""

    assert MyTD2GN.load(tmp_path / "td2gn").critic.n_critics == 2


def test_tau_zero_keeps_the_target_frozen():
    model = TD2GN("MlpPolicy", "Pendulum-v1", tau=0.0, **FAST)
    before = [p.clone() for p in model.critic_target.parameters()]
    model.learn(60)
    assert model._n_updates == 40
    assert all(th.equal(b, p) for b, p in zip(before, model.critic_target.parameters(), strict=True))
    assert any(not th.equal(b, p) for b, p in zip(before, model.critic.parameters(), strict=True))


class BatchNormExtractor(FlattenExtractor):
    """A features extractor with running statistics (as SB3's train/eval-mode tests use)."""

    def __init__(self, observation_space):
        super().__init__(observation_space)
        self.norm = th.nn.BatchNorm1d(self.features_dim)

    def forward(self, observations):
        return self.norm(super().forward(observations))


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_target_critic_takes_the_running_statistics(name):
    algo, kwargs = ALGORITHMS[name]
    policy_kwargs = dict(net_arch=[32, 32], features_extractor_class=BatchNormExtractor)
    model = algo("MlpPolicy", "Pendulum-v1", policy_kwargs=policy_kwargs, **kwargs, **FAST)
    initial = model.critic_target.features_extractor.norm.running_mean.clone()
    model.learn(60)
    online, target = model.critic.features_extractor.norm, model.critic_target.features_extractor.norm
    assert not th.equal(online.running_mean, initial)
    assert th.equal(target.running_mean, online.running_mean) and th.equal(target.running_var, online.running_var)


@pytest.mark.parametrize(("algo", "policy"), [(TD2GN, "CnnPolicy"), (SACLite, "CnnPolicy"), (SACLite, "CnnCNFPolicy")])
def test_cnn_policy_puts_the_normalized_critic_on_nature_cnn_features(algo, policy, tmp_path):
    env = FakeImageEnv(screen_height=40, screen_width=40, n_channels=1, discrete=False)
    model = algo(policy, env, policy_kwargs=dict(net_arch=[32]), **{**FAST, "buffer_size": 200})
    assert isinstance(model.actor.features_extractor, NatureCNN)
    assert isinstance(model.critic.features_extractor, NatureCNN)
    assert model.critic.features_extractor is not model.actor.features_extractor
    assert any(isinstance(m, FeatureGroupNorm) for m in model.critic.q_net.modules())
    model.learn(40)
    obs = env.observation_space.sample()[None]
    action, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "cnn")
    loaded = algo.load(tmp_path / "cnn")
    assert np.allclose(loaded.predict(obs, deterministic=True)[0], action)


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_shared_features_extractor_is_trained_by_the_actor_only(name):
    algo, kwargs = ALGORITHMS[name]
    policy_kwargs = dict(net_arch=[32], share_features_extractor=True, features_extractor_class=BatchNormExtractor)
    model = algo("MlpPolicy", "Pendulum-v1", policy_kwargs=policy_kwargs, **kwargs, **FAST)
    shared = model.actor.features_extractor
    assert model.critic.features_extractor is shared
    assert model.critic_target.features_extractor is not shared
    critic_optimized = {id(p) for group in model.critic.optimizer.param_groups for p in group["params"]}
    assert not any(id(p) in critic_optimized for p in shared.parameters())
    model.learn(60)
    assert model._n_updates == 40


def test_share_features_extractor_false_is_accepted_and_the_default():
    model = TD2GN("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(share_features_extractor=False), **FAST)
    assert model.critic.features_extractor is not model.actor.features_extractor
    assert not TD2GN("MlpPolicy", "Pendulum-v1", **FAST).policy.share_features_extractor


def test_discrete_actions_are_refused_with_sb3s_message():
    with pytest.raises(AssertionError, match="The algorithm only supports"):
        TD2GN("MlpPolicy", gym.make("CartPole-v1"))
