"""Registration with the RL Zoo: algorithms, Optuna samplers, and where the hyperparameter files are.

:func:`register` runs by itself when ``rl_zoo3`` is imported (see ``sb3_stabq_zoo_hook``); calling it again
does nothing. It never writes into the zoo's installed files.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import yaml

from sb3_stabq.aql import AQL, AQLThesis
from sb3_stabq.saclite import SACLite, SACLiteThesis
from sb3_stabq.td2gn import TD2GN, TD2GNThesis

ZOO_ALGOS: dict[str, Any] = {
    "td2gn": TD2GN,
    "aql": AQL,
    "saclite": SACLite,
    "td2gn_thesis": TD2GNThesis,
    "aql_thesis": AQLThesis,
    "saclite_thesis": SACLiteThesis,
}
# `--algo X_thesis`: X's entries with the thesis' configuration as their base (the `thesis` anchor of X.yml in place
# of the package's `defaults`), read through X_thesis.py in the package's hyperparams folder.
THESIS_OF: dict[str, str] = {"td2gn_thesis": "td2gn", "aql_thesis": "aql", "saclite_thesis": "saclite"}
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
    """The file the zoo reads for ``--algo ALGO``: ``ALGO.yml``; ``ALGO.py`` of the package for a thesis name."""
    if algo in THESIS_OF:
        return Path(__file__).resolve().parent.parent / "hyperparams" / f"{algo}.py"
    return hyperparams_dir() / f"{algo}.yml"


def thesis_entries(algo: str) -> dict[str, Any]:
    """
    ``ALGO.yml``'s entries on the thesis' configuration: each entry's merge of the package's defaults
    (``<<: *defaults``) read as a merge of the thesis' (``<<: *thesis``), its own keys kept. These are exactly the
    entries ``--algo ALGO`` read before the defaults changed (benchmarks/results/recipe_1e5, saclite_recipe_1e5).
    """
    text = hyperparams_file(algo).read_text()
    entries: dict[str, Any] = yaml.safe_load(text.replace("<<: *defaults", "<<: *thesis"))
    return entries


def zoo_entries(algo: str) -> dict[str, Any]:
    """The entries (environment id -> hyperparameters) that ``rl_zoo3 train --algo ALGO`` reads for our algorithms."""
    if algo in THESIS_OF:
        return thesis_entries(THESIS_OF[algo])
    entries: dict[str, Any] = yaml.safe_load(hyperparams_file(algo).read_text()) or {}
    return entries


def register() -> None:
    """Add TD2GN, AQL and SACLite to the RL Zoo (``rl_zoo3 train/enjoy --algo td2gn|aql|saclite``, and the thesis'
    configuration as ``td2gn_thesis|aql_thesis|saclite_thesis``)."""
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
