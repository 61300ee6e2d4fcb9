"""The optimized TD2GN/AQL update (batched critic ensemble, fused target update, no critic weight gradients in the
actor loss, Adam on tensors), eager and compiled (``compile_update=True``), computes what a plain implementation of
the same formulas with ``torch.optim.Adam`` computes, on fixed data."""

import copy

import pytest
import torch as th
from stable_baselines3.common.logger import configure
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.utils import polyak_update
from torch import nn

from sb3_stabq import AQL, TD2GN
from sb3_stabq.networks.ensemble import EnsembleLinear

OBS, ACT, BATCH = 5, 3, 64


def _model(algo: str, asymmetry: float, compile_update: bool) -> TD2GN:
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env

    class Box5(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (OBS,))
        action_space = gym.spaces.Box(-1, 1, (ACT,))

        def reset(self, *, seed=None, options=None):
            return self.observation_space.sample(), {}

        def step(self, action):
            return self.observation_space.sample(), 0.0, False, False, {}

    return (AQL if algo == "aql" else TD2GN)(
        "MlpPolicy",
        make_vec_env(Box5),
        tau=0.1,
        asymmetry=asymmetry,
        compile_update=compile_update,
        learning_rate=1e-3,
        policy_kwargs={"net_arch": [32, 32], "norm_groups": 4},
        seed=0,
    )


def _plain_critics(ensemble_critic) -> list[nn.Sequential]:
    """Each member of the batched ensemble as its own nn.Linear -> nn.GroupNorm -> nn.ReLU network."""
    critics = []
    for member in range(ensemble_critic.n_critics):
        layers: list[nn.Module] = []
        for module in [*ensemble_critic.q_net.hidden, ensemble_critic.q_net.head]:
            if isinstance(module, EnsembleLinear):
                linear = nn.Linear(module.in_features, module.out_features)
                linear.weight.data.copy_(module.weight.data[member].T)
                linear.bias.data.copy_(module.bias.data[member, 0])
                layers.append(linear)
            elif isinstance(module, nn.ReLU):
                layers.append(nn.ReLU())
            else:
                layers.append(nn.GroupNorm(module.n_groups, module.width, affine=False, eps=1e-5))
        critics.append(nn.Sequential(*layers))
    return critics


def _assert_same_critics(ensemble_critic, plain: list[nn.Sequential]) -> None:
    linears = [m for m in [*ensemble_critic.q_net.hidden, ensemble_critic.q_net.head] if isinstance(m, EnsembleLinear)]
    for member, network in enumerate(plain):
        plain_linears = [m for m in network if isinstance(m, nn.Linear)]
        for ours, theirs in zip(linears, plain_linears, strict=True):
            assert th.allclose(ours.weight[member].T, theirs.weight, atol=1e-5)
            assert th.allclose(ours.bias[member, 0], theirs.bias, atol=1e-5)


def _noisy(mu: th.Tensor, std: float, clip: float) -> th.Tensor:
    return (mu + (th.randn_like(mu) * std).clamp(-clip, clip)).clamp(-1, 1)


@pytest.mark.parametrize("compile_update", [False, True], ids=["eager", "compiled"])
@pytest.mark.parametrize(("algo", "asymmetry"), [("td2gn", 0.5), ("td2gn", 0.7), ("aql", 0.7)])
def test_optimized_update_equals_plain_reference(algo, asymmetry, compile_update):
    model = _model(algo, asymmetry, compile_update)
    gen = th.Generator().manual_seed(1)
    batch = ReplayBufferSamples(
        observations=th.randn(BATCH, OBS, generator=gen),
        actions=th.rand(BATCH, ACT, generator=gen) * 2 - 1,
        next_observations=th.randn(BATCH, OBS, generator=gen),
        dones=(th.rand(BATCH, 1, generator=gen) < 0.2).float(),
        rewards=th.randn(BATCH, 1, generator=gen),
    )
    model.replay_buffer.sample = lambda *args, **kwargs: batch  # fixed data
    model.set_logger(configure(None, []))

    actor = copy.deepcopy(model.actor)  # the reference actor: the same plain modules, its own copy
    critics = _plain_critics(model.critic)
    targets = _plain_critics(model.critic_target)
    critic_params = [p for c in critics for p in c.parameters()]
    actor_opt = th.optim.Adam(actor.parameters(), lr=1e-3, foreach=False)
    critic_opt = th.optim.Adam(critic_params, lr=1e-3, foreach=False)

    for step in range(3):
        th.manual_seed(100 + step)
        model.train(gradient_steps=1, batch_size=BATCH)
        logged = model.logger.name_to_value

        th.manual_seed(100 + step)  # the same noise, drawn in the same order
        obs, next_obs = batch.observations, batch.next_observations
        with th.no_grad():
            next_actions = _noisy(actor(next_obs), 0.2, 0.3)
            next_q = th.stack([t(th.cat([next_obs, next_actions], 1)) for t in targets]).min(dim=0).values
            y = batch.rewards + (1 - batch.dones) * model.gamma * next_q
        critic_loss = 0.0
        for critic in critics:
            d = critic(th.cat([obs, batch.actions], 1)) - y
            critic_loss = critic_loss + (2 * th.where(d > 0, asymmetry, 1 - asymmetry) * d**2).mean()
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        actions = _noisy(actor(obs), 0.2, 0.3)
        actor_loss = -th.stack([c(th.cat([obs, actions], 1)) for c in critics]).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        actor_opt.step()
        polyak_update(critic_params, [p for t in targets for p in t.parameters()], 0.1)

        assert logged["train/critic_loss"] == pytest.approx(critic_loss.item(), rel=1e-5)
        assert logged["train/actor_loss"] == pytest.approx(actor_loss.item(), rel=1e-5)
        _assert_same_critics(model.critic, critics)
        _assert_same_critics(model.critic_target, targets)
        for ours, theirs in zip(model.actor.parameters(), actor.parameters(), strict=True):
            assert th.allclose(ours, theirs, atol=1e-5)
