# The stand-ins used by the tests of this folder, which are adapted from the tests of
# stable-baselines3 2.9.2 (Copyright (c) 2019 Antonin Raffin) and sb3-contrib 2.9.2
# (Copyright (c) 2020 Stable-Baselines Team), both under the MIT licence: see LICENSE-stable-baselines3
# and LICENSE-sb3-contrib beside this file.
"""
Our algorithms as they stand in for SB3's continuous-action off-policy algorithms.

- ``TD2GN`` and ``AQL06`` (AQL with ``asymmetry=0.6``) for TD3 / DDPG (deterministic actors);
- ``SACLite``, ``SACLiteCNF`` and ``SACLiteVQL`` (SACLite whose ``"MlpPolicy"``/``"MultiInputPolicy"``/...
  aliases are the CNF / VQL policies) for SAC.

The subclasses only change a default (AQL's asymmetry) or the policy aliases, so ``save``/``load`` go through
the package's own code.
"""

from __future__ import annotations

from typing import Any, ClassVar

from stable_baselines3.common.policies import BasePolicy

from sb3_stabq import AQL, TD2GN, SACLite
from sb3_stabq.saclite.policies import CNFActor, VQLActor


class AQL06(AQL):
    """AQL with the default ``asymmetry=0.6`` (AQL itself requires the argument)."""

    def __init__(self, policy: Any, env: Any, asymmetry: float | None = 0.6, **kwargs: Any) -> None:
        super().__init__(policy, env, asymmetry=asymmetry, **kwargs)


def _actor_variant_aliases(tag: str, actor_class: type) -> dict[str, type[BasePolicy]]:
    """
    SACLite's policy aliases with the ``tag`` ("CNF", "VQL") actor: ``"MlpPolicy"`` is ``CNFPolicy``,
    ``"MultiInputPolicy"`` is ``MultiInputCNFPolicy``, and any other ``"<Kind>Policy"`` alias (e.g. a
    ``"CnnPolicy"``) is ``SACLite``'s ``"<Kind>CNFPolicy"`` if it has one, else a subclass of that policy with
    the CNF actor.
    """
    base = SACLite.policy_aliases
    aliases: dict[str, type[BasePolicy]] = {}
    for alias, policy_class in base.items():
        if "CNF" in alias or "VQL" in alias or not alias.endswith("Policy"):
            continue
        kind = alias[: -len("Policy")]
        name = f"{'' if kind == 'Mlp' else kind}{tag}Policy"
        if name in base:
            aliases[alias] = base[name]
        else:
            variant = type(name, (policy_class,), {"actor_class": actor_class, "__module__": __name__})
            globals()[name] = variant  # importable by name, so that a saved model refers to it
            aliases[alias] = variant
    return aliases


class SACLiteCNF(SACLite):
    """SACLite with the conditional normalizing-flow actor under SB3's policy names."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **SACLite.policy_aliases,
        **_actor_variant_aliases("CNF", CNFActor),
    }


class SACLiteVQL(SACLite):
    """SACLite with the variational (VQL) actor under SB3's policy names."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **SACLite.policy_aliases,
        **_actor_variant_aliases("VQL", VQLActor),
    }


# Stand-ins for TD3 / DDPG (deterministic policy) and for SAC (stochastic policy).
DETERMINISTIC_ALGOS = [TD2GN, AQL06]
STOCHASTIC_ALGOS = [SACLite, SACLiteCNF, SACLiteVQL]
ALL_ALGOS = DETERMINISTIC_ALGOS + STOCHASTIC_ALGOS
# One deterministic and one stochastic algorithm, for the slow tests of code that all our algorithms share
# (callbacks, env wrappers, observation preprocessing), where SB3 also tests a single algorithm.
REPRESENTATIVE_ALGOS = [TD2GN, SACLite]
