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
