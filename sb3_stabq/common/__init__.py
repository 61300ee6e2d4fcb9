"""The import paths of before the package was split into ``networks``, ``update`` and ``infra`` (commit abdc283).

Saved run configurations and commands name callbacks by these paths (``sb3_stabq.common.resume.ResumableTraining``
in a zoo run's ``config.yml``), and pickles name classes by them: ``import sb3_stabq.common.X`` gives the module of
its new room. New code imports from the rooms (docs/misc/architecture.md).
"""

import importlib
import sys

MOVED = {
    **dict.fromkeys(("actors", "critics", "distributions", "ensemble", "flows", "layers", "native", "policies"), "networks"),
    **dict.fromkeys(("asymmetry", "compile", "losses", "off_policy", "optim"), "update"),
    **dict.fromkeys(("callbacks", "checkpoint", "memory", "resume"), "infra"),
}
for _name, _room in MOVED.items():
    sys.modules[f"{__name__}.{_name}"] = importlib.import_module(f"sb3_stabq.{_room}.{_name}")
