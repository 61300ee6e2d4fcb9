"""Policies of TD2GN: a deterministic tanh actor and the normalized twin-critic ensemble."""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.torch_layers import CombinedExtractor, NatureCNN
from stable_baselines3.common.type_aliases import PyTorchObs

from sb3_stabq.networks.actors import MlpActorBase
from sb3_stabq.networks.layers import float32_output, orthogonal_linear
from sb3_stabq.networks.policies import EnsembleCriticPolicy


class DeterministicActor(MlpActorBase):
    """
    The actor mu(s) = tanh(f(s)) of DDPG/TD3, with optional normalization of its hidden layers.
    Orthogonal init with gain sqrt(2), the output layer with gain 1 (thesis 3.2). The arguments are those of
    :class:`~sb3_stabq.networks.actors.MlpActorBase`.
    """

    supports_residual = True

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.mu = orthogonal_linear(self.latent_dim_pi, self.action_dim, gain=1.0)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        """:return: mu(s) in [-1, 1]"""
        return th.tanh(float32_output(self.mu, self.latent(self.features(obs))))

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        # Exploration noise is added by the algorithm; the policy itself is deterministic.
        return self(observation)


class TD2GNPolicy(EnsembleCriticPolicy):
    """
    The deterministic actor and the normalized critic ensemble of TD2GN; the arguments are those of
    :class:`~sb3_stabq.networks.policies.EnsembleCriticPolicy` (``actor_norm`` for the actor's hidden layers).
    """

    actor_class = DeterministicActor
    actor: DeterministicActor


MlpPolicy = TD2GNPolicy


class CnnPolicy(TD2GNPolicy):
    """:class:`TD2GNPolicy` for image observations: ``NatureCNN`` features, the normalized critic on top."""

    default_features_extractor_class = NatureCNN


class MultiInputPolicy(TD2GNPolicy):
    """:class:`TD2GNPolicy` for Dict observations (``CombinedExtractor``), e.g. with ``HerReplayBuffer``."""

    default_features_extractor_class = CombinedExtractor
