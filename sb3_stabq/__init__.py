"""sb3-stabq: Stable-Baselines3 algorithms of *Stabilizing Q-Learning for Continuous Control*."""

from importlib.metadata import PackageNotFoundError, version

import sb3_stabq.envs  # noqa: F401  (registers Navigation{n}D-v0)
from sb3_stabq.aql import AQL, AQLThesis
from sb3_stabq.saclite import SACLite, SACLiteThesis
from sb3_stabq.td2gn import TD2GN, TD2GNThesis
from sb3_stabq.update.off_policy import ModelLoadError, NonFiniteLossError

try:
    __version__ = version("sb3-stabq")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"

__all__ = [
    "AQL",
    "TD2GN",
    "AQLThesis",
    "ModelLoadError",
    "NonFiniteLossError",
    "SACLite",
    "SACLiteThesis",
    "TD2GNThesis",
    "__version__",
]
