"""Registration with the RL Zoo: algorithms, Optuna samplers, and where the hyperparameter files are.

:func:`register` runs by itself when ``rl_zoo3`` is imported (see ``sb3_stabq_zoo_hook``); calling it again
does nothing. It never writes into the zoo's installed files.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

from sb3_stabq.aql import AQL
from sb3_stabq.saclite import SACLite
from sb3_stabq.td2gn import TD2GN

ZOO_ALGOS: dict[str, Any] = {"td2gn": TD2GN, "aql": AQL, "saclite": SACLite}
_registered = False


def hyperparams_dir() -> Path:
    """
    The folder of ``td2gn.yml``, ``aql.yml``, ``saclite.yml``: ``$SB3_STABQ_HYPERPARAMS`` if set, else the
    package's ``sb3_stabq/hyperparams`` (shipped in the wheel; ``hyperparams/`` in the repository links to it).
    """
    if "SB3_STABQ_HYPERPARAMS" in os.environ:
        return Path(os.environ["SB3_STABQ_HYPERPARAMS"])
    return Path(__file__).resolve().parent.parent / "hyperparams"


def hyperparams_file(algo: str) -> Path:
    return hyperparams_dir() / f"{algo}.yml"


def register() -> None:
    """Add TD2GN, AQL and SACLite to the RL Zoo (``rl_zoo3 train/enjoy --algo td2gn|aql|saclite``)."""
    global _registered
    if _registered:
        return
    import rl_zoo3.utils
    from rl_zoo3 import exp_manager, hyperparams_opt

    from sb3_stabq.envs import register_navigation_envs, register_optional_envs
    from sb3_stabq.zoo.samplers import CONVERTERS, SAMPLERS

    rl_zoo3.utils.ALGOS.update(ZOO_ALGOS)
    hyperparams_opt.HYPERPARAMS_SAMPLER.update(SAMPLERS)
    hyperparams_opt.HYPERPARAMS_CONVERTER.update(CONVERTERS)
    _use_our_hyperparams_by_default(exp_manager.ExperimentManager)
    _explain_missing_hyperparameters(exp_manager.ExperimentManager)
    register_navigation_envs()
    register_optional_envs()
    _registered = True


def _use_our_hyperparams_by_default(manager_class: Any) -> None:
    """Without ``--conf-file`` the zoo reads ``rl_zoo3/hyperparams/{algo}.yml``; for our algorithms, read ours."""
    original_init = manager_class.__init__

    @functools.wraps(original_init)
    def __init__(self: Any, args: Any, algo: str, *more: Any, **kwargs: Any) -> None:
        if algo in ZOO_ALGOS and not kwargs.get("config"):
            kwargs["config"] = str(hyperparams_file(algo))
        original_init(self, args, algo, *more, **kwargs)

    manager_class.__init__ = __init__


def _explain_missing_hyperparameters(manager_class: Any) -> None:
    """
    For our algorithms: refuse an environment that cannot work at all (a discrete action space; our YAML files'
    ``default`` entry would otherwise take it), and where a YAML file has neither an entry for the environment nor a
    ``default`` one (the zoo says only "Hyperparameters not found"), say how to add one.
    """
    original = manager_class.read_hyperparameters

    @functools.wraps(original)
    def read_hyperparameters(self: Any) -> Any:
        if self.algo in ZOO_ALGOS:
            import gymnasium as gym

            action_space = gym.make(self.env_name.gym_id).action_space
            if not isinstance(action_space, gym.spaces.Box):
                raise ValueError(
                    f"{self.algo} needs a continuous (Box) action space, and {self.env_name.gym_id} has {action_space}: "
                    "use an environment with continuous actions, or an algorithm for discrete ones (e.g. --algo dqn)."
                )
        try:
            return original(self)
        except ValueError as error:
            if self.algo not in ZOO_ALGOS or "Hyperparameters not found" not in str(error):
                raise
            raise ValueError(
                f"{error}: add an entry for {self.env_name.gym_id} (or a `default` one) to that file (see the thesis' "
                "entries in sb3_stabq/hyperparams), or pass --conf-file FILE or --hyperparams KEY:VALUE ..."
            ) from error

    manager_class.read_hyperparameters = read_hyperparameters
