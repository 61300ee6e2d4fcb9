"""Stochastic actors of SACLite (thesis 2.1.2): squashed Gaussian, conditional normalizing flow, VQL.

Every actor works in SB3's squashed action space [-1, 1] and provides
``action_log_prob(obs) -> (actions, log_prob)`` (a reparameterized sample and the log-density used by the
actor loss) and ``log_prob(obs, actions)``.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import torch as th
from stable_baselines3.common.torch_layers import CombinedExtractor, NatureCNN
from stable_baselines3.common.type_aliases import PyTorchObs
from torch import nn

from sb3_stabq.networks.actors import MlpActorBase
from sb3_stabq.networks.distributions import (
    LOG_STD_MAX,
    LOG_STD_MIN,
    atanh_preimage,
    gaussian_log_prob,
    squashed_gaussian_log_prob,
    tanh_log_abs_det_jacobian,
)
from sb3_stabq.networks.flows import ConditionalRealNVP
from sb3_stabq.networks.layers import float32_output, normalized_mlp, orthogonal_linear
from sb3_stabq.networks.policies import EnsembleCriticPolicy


class GaussianHead(nn.Module):
    """Mean and clamped log-std of a diagonal Gaussian from features: ``Linear(dim)`` each, gain 1."""

    def __init__(self, in_features: int, dim: int) -> None:
        super().__init__()
        self.mean = orthogonal_linear(in_features, dim, gain=1.0)
        self.log_std = orthogonal_linear(in_features, dim, gain=1.0)

    def forward(self, latent: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return float32_output(self.mean, latent), float32_output(self.log_std, latent).clamp(LOG_STD_MIN, LOG_STD_MAX)


def _sample(mean: th.Tensor, log_std: th.Tensor) -> th.Tensor:
    """Reparameterized sample of ``N(mean, exp(log_std)^2)``."""
    return mean + th.exp(log_std) * th.randn_like(mean)


class StochasticActor(MlpActorBase):
    """Base of the stochastic actors; the arguments are those of :class:`~sb3_stabq.networks.actors.MlpActorBase`."""

    @abstractmethod
    def action_log_prob(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        """:return: reparameterized actions in [-1, 1], ``(batch, action_dim)``, and their log-density ``(batch,)``"""

    @abstractmethod
    def log_prob(self, obs: PyTorchObs, actions: th.Tensor) -> th.Tensor:
        """:return: ``log pi(actions | obs)``, ``(batch,)``"""

    @abstractmethod
    def mode(self, obs: PyTorchObs) -> th.Tensor:
        """:return: the deterministic action"""

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.mode(obs) if deterministic else self.action_log_prob(obs)[0]

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self(observation, deterministic)


class SquashedGaussianActor(StochasticActor):
    """``a = tanh(z)``, ``z ~ N(mu(s), sigma(s)^2)``; exact log-density; the mode-like action is ``tanh(mu(s))``."""

    supports_residual = True

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.head = GaussianHead(self.latent_dim_pi, self.action_dim)

    def _gaussian(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        return self.head(self.latent(self.features(obs)))

    def action_log_prob(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        mean, log_std = self._gaussian(obs)
        z = _sample(mean, log_std)
        return th.tanh(z), squashed_gaussian_log_prob(z, mean, log_std)

    def log_prob(self, obs: PyTorchObs, actions: th.Tensor) -> th.Tensor:
        mean, log_std = self._gaussian(obs)
        return squashed_gaussian_log_prob(atanh_preimage(actions), mean, log_std)

    def mode(self, obs: PyTorchObs) -> th.Tensor:
        return th.tanh(self._gaussian(obs)[0])


class CNFActor(StochasticActor):
    """
    Conditional normalizing flow (thesis 2.1.2): ``z0 ~ N(mu(s), sigma(s)^2)``, ``z = g(z0 | s)`` through
    ``n_flow_layers`` state-conditioned RealNVP couplings, ``a = tanh(z)``. Exact log-density by change of
    variables: ``log pi(a|s) = log N(z0) - log|det dg/dz0| - sum log(1 - a^2)``. The mode-like action is
    the flow of the mean latent, ``tanh(g(mu(s) | s))``.

    :param n_flow_layers: coupling layers
    :param flow_net_arch: hidden widths of each coupling's scale/shift network
    """

    def __init__(self, *args: Any, n_flow_layers: int = 2, flow_net_arch: list[int] | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.n_flow_layers = n_flow_layers
        self.flow_net_arch = [64, 64] if flow_net_arch is None else flow_net_arch
        self.head = GaussianHead(self.latent_dim_pi, self.action_dim)
        self.flow = ConditionalRealNVP(self.action_dim, self.latent_dim_pi, n_flow_layers, self.flow_net_arch)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(n_flow_layers=self.n_flow_layers, flow_net_arch=self.flow_net_arch)
        return data

    def action_log_prob(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        latent = self.latent(self.features(obs))
        mean, log_std = self.head(latent)
        z0 = _sample(mean, log_std)
        z, log_det = self.flow(z0, latent)
        return th.tanh(z), gaussian_log_prob(z0, mean, log_std) - log_det - tanh_log_abs_det_jacobian(z)

    def log_prob(self, obs: PyTorchObs, actions: th.Tensor) -> th.Tensor:
        latent = self.latent(self.features(obs))
        mean, log_std = self.head(latent)
        z = atanh_preimage(actions)
        z0, log_det = self.flow.inverse(z, latent)
        return gaussian_log_prob(z0, mean, log_std) - log_det - tanh_log_abs_det_jacobian(z)

    def mode(self, obs: PyTorchObs) -> th.Tensor:
        latent = self.latent(self.features(obs))
        return th.tanh(self.flow(self.head(latent)[0], latent)[0])


class VQLActor(StochasticActor):
    """
    Variational Q-learning actor (thesis 2.1.2): ``z ~ pi(z|s)`` (Gaussian, ``latent_dim``), then
    ``a ~ pi(a|z,s)`` (squashed Gaussian), with an inference network ``q(z|a,s)`` (Gaussian).

    ``action_log_prob`` returns the thesis' training estimate
    ``log pi(a|z,s) + log pi(z|s) - log q(z|a,s)`` at the sampled (z, a): its expectation upper-bounds
    ``E[log pi(a|s)]`` (the entropy estimate is a lower bound), by ``E[KL(pi(z|a,s) || q(z|a,s))]``.
    ``log_prob(obs, a)`` has no sampled z; it draws ``z ~ q(z|a,s)`` and returns the same expression there,
    an unbiased estimate of the ELBO, which lower-bounds ``log pi(a|s)``. Both are estimates, not the exact
    density. ``inference_log_prob`` is the term that fits q by maximum likelihood on the actor's samples.

    :param latent_dim: dimension of z
    """

    def __init__(self, *args: Any, latent_dim: int = 2, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.latent_dim = latent_dim
        hidden = self.net_arch or [256]
        self.latent_head = GaussianHead(self.latent_dim_pi, latent_dim)
        self.action_net = normalized_mlp(self.latent_dim_pi + latent_dim, hidden[-1:], self.actor_norm, self.norm_groups)
        self.action_head = GaussianHead(hidden[-1], self.action_dim)
        self.inference_net = normalized_mlp(self.features_dim + self.action_dim, hidden, self.actor_norm, self.norm_groups)
        self.inference_head = GaussianHead(hidden[-1], latent_dim)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(latent_dim=self.latent_dim)
        return data

    def _action_gaussian(self, latent: th.Tensor, z: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.action_head(self.action_net(th.cat([latent, z], dim=-1)))

    def _inference_gaussian(self, features: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.inference_head(self.inference_net(th.cat([features, actions], dim=-1)))

    def _bound_terms(self, features: th.Tensor, latent: th.Tensor, z: th.Tensor, u: th.Tensor) -> th.Tensor:
        """``log pi(a|z,s) + log pi(z|s) - log q(z|a,s)`` with ``a = tanh(u)``."""
        z_mean, z_log_std = self.latent_head(latent)
        a_mean, a_log_std = self._action_gaussian(latent, z)
        q_mean, q_log_std = self._inference_gaussian(features, th.tanh(u))
        return (
            squashed_gaussian_log_prob(u, a_mean, a_log_std)
            + gaussian_log_prob(z, z_mean, z_log_std)
            - gaussian_log_prob(z, q_mean, q_log_std)
        )

    def sample_with_latent(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor, th.Tensor, th.Tensor]:
        """:return: actions, training log-prob estimate, the latent z and the state features"""
        features = self.features(obs)
        latent = self.latent(features)
        z = _sample(*self.latent_head(latent))
        u = _sample(*self._action_gaussian(latent, z))
        return th.tanh(u), self._bound_terms(features, latent, z, u), z, features

    def action_log_prob(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        actions, log_prob, _, _ = self.sample_with_latent(obs)
        return actions, log_prob

    def inference_log_prob(self, features: th.Tensor, actions: th.Tensor, z: th.Tensor) -> th.Tensor:
        """``log q(z | a, s)`` (gradients reach q only when ``actions`` and ``z`` are detached)."""
        return gaussian_log_prob(z, *self._inference_gaussian(features, actions))

    def log_prob(self, obs: PyTorchObs, actions: th.Tensor) -> th.Tensor:
        features = self.features(obs)
        z = _sample(*self._inference_gaussian(features, actions))
        return self._bound_terms(features, self.latent(features), z, atanh_preimage(actions))

    def mode(self, obs: PyTorchObs) -> th.Tensor:
        latent = self.latent(self.features(obs))
        return th.tanh(self._action_gaussian(latent, self.latent_head(latent)[0])[0])


class SACLitePolicy(EnsembleCriticPolicy):
    """
    SACLite's actor (``actor_class``, the squashed Gaussian here) and normalized critic ensemble; the arguments
    are those of :class:`~sb3_stabq.networks.policies.EnsembleCriticPolicy` (``actor_norm``, and ``actor_kwargs``
    such as ``n_flow_layers`` for CNF or ``latent_dim`` for VQL).
    """

    actor_class: type[StochasticActor] = SquashedGaussianActor
    actor: StochasticActor


class CNFPolicy(SACLitePolicy):
    """SACLite with the conditional normalizing-flow actor (``actor_kwargs=dict(n_flow_layers=...)``)."""

    actor_class = CNFActor


class VQLPolicy(SACLitePolicy):
    """SACLite with the variational (VQL) actor (``actor_kwargs=dict(latent_dim=...)``)."""

    actor_class = VQLActor


class CnnPolicy(SACLitePolicy):
    """Squashed-Gaussian SACLite policy for image observations (``NatureCNN`` features)."""

    default_features_extractor_class = NatureCNN


class CnnCNFPolicy(CNFPolicy):
    """CNF SACLite policy for image observations (``NatureCNN`` features)."""

    default_features_extractor_class = NatureCNN


class CnnVQLPolicy(VQLPolicy):
    """VQL SACLite policy for image observations (``NatureCNN`` features)."""

    default_features_extractor_class = NatureCNN


class MultiInputPolicy(SACLitePolicy):
    """Squashed-Gaussian SACLite policy for Dict observations (``CombinedExtractor``)."""

    default_features_extractor_class = CombinedExtractor


class MultiInputCNFPolicy(CNFPolicy):
    """CNF SACLite policy for Dict observations (``CombinedExtractor``)."""

    default_features_extractor_class = CombinedExtractor


class MultiInputVQLPolicy(VQLPolicy):
    """VQL SACLite policy for Dict observations (``CombinedExtractor``)."""

    default_features_extractor_class = CombinedExtractor


MlpPolicy = SACLitePolicy
