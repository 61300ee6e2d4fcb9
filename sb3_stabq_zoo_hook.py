"""Registers sb3-stabq with the RL Zoo the moment ``rl_zoo3`` is imported.

Installed next to the package with the one-line ``sb3_stabq_zoo.pth``, which Python's ``site`` runs at
start-up. This module uses the standard library only and imports nothing else: a program that never imports
``rl_zoo3`` pays for one small entry on ``sys.meta_path``. When ``rl_zoo3`` is imported, its import finishes
as usual and then ``sb3_stabq.zoo.register()`` adds TD2GN, AQL and SACLite to ``rl_zoo3.ALGOS``, their
Optuna samplers, and their hyperparameter files. Set ``SB3_STABQ_ZOO_HOOK=0`` to turn this off.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import os
import sys
import warnings
from collections.abc import Sequence
from types import ModuleType
from typing import Any

TARGET = "rl_zoo3"


class _RegisterAfterLoad(importlib.abc.Loader):
    """Wraps ``rl_zoo3``'s loader: execute the module, then register sb3-stabq."""

    def __init__(self, loader: importlib.abc.Loader) -> None:
        self._loader = loader

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._loader.exec_module(module)
        try:
            from sb3_stabq.zoo import register

            register()
        except Exception as error:  # never break the zoo itself
            warnings.warn(f"sb3-stabq could not register its algorithms with the RL Zoo: {error!r}", stacklevel=2)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._loader, name)


class ZooImportHook(importlib.abc.MetaPathFinder):
    """A one-shot finder: answers only for ``rl_zoo3``, with the real spec and a wrapped loader."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != TARGET:
            return None
        remove()
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _RegisterAfterLoad(spec.loader)
        return spec


def install() -> None:
    """Put the hook first on ``sys.meta_path`` (unless ``SB3_STABQ_ZOO_HOOK=0`` or rl_zoo3 is already imported)."""
    if os.environ.get("SB3_STABQ_ZOO_HOOK", "1") == "0" or TARGET in sys.modules:
        return
    if not any(isinstance(finder, ZooImportHook) for finder in sys.meta_path):
        sys.meta_path.insert(0, ZooImportHook())


def remove() -> None:
    sys.meta_path[:] = [finder for finder in sys.meta_path if not isinstance(finder, ZooImportHook)]


install()
