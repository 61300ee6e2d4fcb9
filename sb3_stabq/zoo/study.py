"""Turn a finished Optuna study of the zoo's ``-optimize`` into the entry to paste into ``hyperparams/{algo}.yml``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import yaml

from sb3_stabq.zoo import ZOO_ALGOS, zoo_entries


def zoo_storage(storage: str) -> Any:
    """The storage as ``rl_zoo3 --storage`` opens it: a path ending in ``.log`` is an Optuna journal file, anything else
    a database URL (``sb3-stabq tune-alpha``'s workers add heartbeats: ``sb3_stabq.bench.tune_alpha.heartbeat_storage``)."""
    import optuna

    if storage.endswith(".log"):
        return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(storage))  # type: ignore[attr-defined]
    return storage


def _as_zoo_value(value: Any) -> Any:
    """The zoo's YAML writes dictionaries of keyword arguments as ``dict(...)`` strings."""
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{key}={item!r}" for key, item in value.items()) + ")"
    return value


def best_params_entry(storage: str, study_name: str, algo: str, env_id: str) -> dict[str, Any]:
    """
    The YAML entry ``{env_id: {...}}``: the environment's current entry in ``hyperparams/{algo}.yml`` (budget,
    policy, wrappers), updated with the study's best trial converted to constructor arguments.
    """
    import optuna

    from sb3_stabq.zoo import register

    register()  # imports rl_zoo3 first: the samplers module imports it, and its start-up hook imports the samplers
    from sb3_stabq.zoo.samplers import CONVERTERS

    study = optuna.load_study(storage=zoo_storage(storage), study_name=study_name)
    completed = [trial for trial in study.trials if trial.state == optuna.trial.TrialState.COMPLETE]
    if not completed:
        raise ValueError(f"Study {study_name!r} in {storage} has no completed trial yet: run more trials first.")
    best = study.best_trial
    entry = dict(zoo_entries(algo).get(env_id, {}))
    converted = CONVERTERS[algo](best.params)
    policy_kwargs = converted.pop("policy_kwargs", {})
    entry.update(converted)
    if policy_kwargs:
        entry["policy_kwargs"] = policy_kwargs
    entry = {key: _as_zoo_value(value) for key, value in entry.items()}
    return {env_id: entry}


def best_params_main(argv: Sequence[str]) -> None:
    parser = argparse.ArgumentParser(prog="python -m sb3_stabq.zoo best-params", description=__doc__)
    parser.add_argument(
        "--storage", required=True, help="as given to rl_zoo3 --storage (sqlite:///x.db, x.log, postgresql://...)"
    )
    parser.add_argument("--study-name", required=True)
    parser.add_argument("--algo", required=True, choices=sorted(ZOO_ALGOS))
    parser.add_argument("--env", required=True)
    args = parser.parse_args(argv)
    entry = best_params_entry(args.storage, args.study_name, args.algo, args.env)
    print(f"# best trial of study {args.study_name!r}; paste into hyperparams/{args.algo}.yml")
    print(yaml.safe_dump(entry, sort_keys=False), end="")
