"""Environments of the thesis: Navigation-ND, DeepMind Control (through shimmy) and Gymnasium-Robotics."""

import contextlib
import importlib
import io
import warnings

import gymnasium as gym

from sb3_stabq.envs.dmc import FlattenFloat32Observation
from sb3_stabq.envs.navigation import NAVIGATION_DIMENSIONS, NavigationEnv, register_navigation_envs

#: packages whose environments are registered by :func:`register_optional_envs` when installed
OPTIONAL_ENV_PACKAGES = ("shimmy", "gymnasium_robotics")  # dm_control/...-v0, FetchReach-v4, ...


def register_optional_envs() -> list[str]:
    """Register the environments of the installed optional packages; returns their names."""
    registered = []
    for name in OPTIONAL_ENV_PACKAGES:
        try:
            # Quietly: without a display, dm_control's GLFW warns that DISPLAY is missing (rendering is not used
            # here), and gymnasium-robotics prints a notice about its Adroit tasks on every import.
            with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
                warnings.simplefilter("ignore")
                module = importlib.import_module(name)
        except ImportError:
            continue
        gym.register_envs(module)
        registered.append(name)
    return registered


register_navigation_envs()

__all__ = [
    "NAVIGATION_DIMENSIONS",
    "OPTIONAL_ENV_PACKAGES",
    "FlattenFloat32Observation",
    "NavigationEnv",
    "register_navigation_envs",
    "register_optional_envs",
]
