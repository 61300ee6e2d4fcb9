"""Optuna samplers of the RL Zoo's ``-optimize`` for TD2GN, AQL and SACLite.

Each sampler draws the raw parameters (recorded in the study) and returns them through the matching
converter, which the zoo also uses to rebuild hyperparameters from a stored trial (``HYPERPARAMS_CONVERTER``).
The generic parts (gamma, batch size, net_arch) reuse the zoo's own ``convert_offpolicy_params``.
"""

from __future__ import annotations

from typing import Any

import optuna
from rl_zoo3.hyperparams_opt import convert_offpolicy_params, sample_her_params

from sb3_stabq.zoo import THESIS_OF

# The zoo's names: small [64, 64], medium [256, 256], big [400, 300], large [256, 256, 256] (any width works:
# GroupNorm picks each layer's groups, see sb3_stabq.networks.layers.group_count).
NET_ARCHS = ["small", "medium", "big", "large"]


def _sample_common(trial: optuna.Trial) -> dict[str, Any]:
    """What every algorithm of the package tunes: discount, learning rate, batch size, EMA rate, width, norm."""
    return {
        "one_minus_gamma": trial.suggest_float("one_minus_gamma", 0.0001, 0.03, log=True),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 2e-3, log=True),
        "batch_size_pow": trial.suggest_int("batch_size_pow", 6, 9),
        "tau": trial.suggest_float("tau", 0.001, 0.05, log=True),
        "net_arch": trial.suggest_categorical("net_arch", NET_ARCHS),
        "critic_norm": trial.suggest_categorical("critic_norm", ["group", "layer"]),
    }


def convert_stabq_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters -> constructor arguments (``critic_norm`` goes into ``policy_kwargs``)."""
    params = dict(sampled_params)
    critic_norm = params.pop("critic_norm", None)
    hyperparams = convert_offpolicy_params(params)
    if critic_norm is not None:
        hyperparams["policy_kwargs"]["critic_norm"] = critic_norm
    return hyperparams


def _finish(trial: optuna.Trial, params: dict[str, Any], additional_args: dict[str, Any]) -> dict[str, Any]:
    trial.set_user_attr("gamma", 1 - params["one_minus_gamma"])
    trial.set_user_attr("batch_size", 2 ** params["batch_size_pow"])
    if additional_args.get("using_her_replay_buffer"):
        params = sample_her_params(trial, params, additional_args["her_kwargs"])
    return convert_stabq_params(params)


def sample_td2gn_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
    """TD2GN: the common parameters, exploration noise, and the asymmetry of its twin-critic loss (table 3.1's range)."""
    params = _sample_common(trial)
    params["exploration_noise"] = trial.suggest_float("exploration_noise", 0.05, 0.5)
    params["asymmetry"] = trial.suggest_float("asymmetry", 0.05, 0.99)
    return _finish(trial, params, additional_args)


def sample_aql_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
    """
    AQL: alpha over [0.05, 0.99] (thesis table 3.1 spans 0.1-0.99), exploration noise, the common parameters.
    This searches alpha jointly with the others; ``sb3-stabq tune-alpha`` tunes alpha alone, several seeds a trial.
    """
    params = _sample_common(trial)
    params["asymmetry"] = trial.suggest_float("asymmetry", 0.05, 0.99)
    params["exploration_noise"] = trial.suggest_float("exploration_noise", 0.05, 0.5)
    return _finish(trial, params, additional_args)


def sample_saclite_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
    """SACLite: the common parameters and beta (automatic tuning, or fixed as in thesis table 2.3)."""
    params = _sample_common(trial)
    params["ent_coef"] = trial.suggest_categorical("ent_coef", ["auto", "auto_0.1", 1e-7, 1e-3, 0.01, 0.1])
    return _finish(trial, params, additional_args)


SAMPLERS = {"td2gn": sample_td2gn_params, "aql": sample_aql_params, "saclite": sample_saclite_params}
SAMPLERS.update({thesis: SAMPLERS[algo] for thesis, algo in THESIS_OF.items()})  # the same search spaces
CONVERTERS = dict.fromkeys(SAMPLERS, convert_stabq_params)
