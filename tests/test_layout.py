"""The package's rooms import one way (docs/misc/architecture.md), and what was saved before the rooms were split
(``sb3_stabq.common`` until commit abdc283) still loads: committed agents, and a checkpoint that resumes."""

import ast
import importlib
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

PACKAGE = Path(__file__).resolve().parent.parent / "sb3_stabq"
DATA = Path(__file__).resolve().parent / "data"

# Each room may import its own modules and those of lower layers only: cli -> bench -> zoo -> algorithms -> update ->
# networks; infra (checkpoints, resume, callbacks, memory) and envs stand beside networks and import no other room.
LAYERS = {
    "networks": 0,
    "infra": 0,
    "envs": 0,
    "update": 1,
    "td2gn": 2,
    "aql": 2,
    "saclite": 2,
    "zoo": 3,
    "bench": 4,
    "cli": 5,
    "hyperparams": 4,  # the zoo's files; the thesis names' two Python files read the YAML through zoo/
    "__init__": 2,  # sb3_stabq/__init__.py: the algorithms' names, ``from sb3_stabq import TD2GN``
}


def _room(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "sb3_stabq" or len(parts) == 1:
        return None
    is_room = (PACKAGE / parts[1]).is_dir() or (PACKAGE / f"{parts[1]}.py").exists()
    return parts[1] if is_room and parts[1] != "__init__" else "__init__"


def _imports(path: Path) -> set[str]:
    """The sb3_stabq modules ``path`` imports, at its top and inside functions."""
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            base = node.module
            if node.level:  # a relative import
                base = ".".join([*module.split(".")[: -node.level], node.module])
            found |= {base} | {f"{base}.{alias.name}" for alias in node.names}
    return {name for name in found if name.startswith("sb3_stabq.")}


def _package_modules() -> list[Path]:
    return [path for path in PACKAGE.rglob("*.py") if "common" not in path.relative_to(PACKAGE).parts]


def test_every_module_belongs_to_a_room():
    rooms = {path.relative_to(PACKAGE).parts[0].removesuffix(".py") for path in _package_modules()}
    assert rooms <= set(LAYERS), f"rooms without a layer: {sorted(rooms - set(LAYERS))}"


def test_rooms_import_only_their_own_and_lower_layers():
    wrong = []
    for path in _package_modules():
        here = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
        for name in _imports(path):
            there = _room(name)
            if there is None or there == here:
                continue
            if there == "common" or (LAYERS[there] >= LAYERS[here] and not (LAYERS[there] == LAYERS[here] == 2)):
                wrong.append(f"{path.relative_to(PACKAGE.parent)} imports {name}")
    assert not wrong, "imports against the layers of docs/misc/architecture.md:\n" + "\n".join(sorted(wrong))


def test_the_algorithms_import_each_other_without_a_cycle():
    algorithms = [room for room, layer in LAYERS.items() if layer == 2 and room != "__init__"]
    edges = {
        room: {_room(name) for path in (PACKAGE / room).glob("*.py") for name in _imports(path)} & set(algorithms) - {room}
        for room in algorithms
    }
    for room, targets in edges.items():
        for target in targets:
            assert room not in edges[target], f"{room} and {target} import each other"


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("sb3_stabq.common.resume", "sb3_stabq.infra.resume"),
        ("sb3_stabq.common.callbacks", "sb3_stabq.infra.callbacks"),
        ("sb3_stabq.common.checkpoint", "sb3_stabq.infra.checkpoint"),
        ("sb3_stabq.common.policies", "sb3_stabq.networks.policies"),
        ("sb3_stabq.common.off_policy", "sb3_stabq.update.off_policy"),
        ("sb3_stabq.common.losses", "sb3_stabq.update.losses"),
    ],
)
def test_the_paths_of_before_the_split_name_the_same_modules(old, new):
    # Run configs (config.yml, the runner's commands) name callbacks by their old paths, and pickles name classes.
    assert importlib.import_module(old) is importlib.import_module(new)


def test_a_committed_agent_of_before_the_split_loads_and_acts():
    from sb3_stabq import AQL

    zips = sorted((PACKAGE.parent / "benchmarks/results/halfcheetah_1m/runs").glob("*/AQL-0.5/seed_0/*/*/HalfCheetah-v4.zip"))
    if not zips:
        pytest.skip("the committed halfcheetah_1m agents are not in this checkout")
    model = AQL.load(zips[-1], device="cpu")
    observations = np.zeros((4, 17), dtype=np.float32)
    actions, _ = model.predict(observations, deterministic=True)
    again, _ = AQL.load(zips[-1], device="cpu").predict(observations, deterministic=True)
    assert actions.shape == (4, 6) and np.all(np.abs(actions) <= 1) and np.array_equal(actions, again)


class _GoOn(BaseCallback):
    def _on_step(self) -> bool:
        return True


def test_a_checkpoint_of_before_the_split_resumes(tmp_path):
    import sys

    sys.path.insert(0, str(DATA))
    try:
        from make_legacy_checkpoint import CHECKPOINT_FREQ, legacy_model
    finally:
        sys.path.remove(str(DATA))
    from sb3_stabq import TD2GN, TD2GNThesis
    from sb3_stabq.infra.callbacks import QOverestimationCallback
    from sb3_stabq.infra.resume import ResumableTraining

    folder = tmp_path / "checkpoints"
    shutil.copytree(DATA / "legacy_checkpoint", folder)
    saved = TD2GN.load(folder / f"step_{CHECKPOINT_FREQ}" / "model.zip", device="cpu")
    observations = np.linspace(-1, 1, 12, dtype=np.float32).reshape(4, 3)

    class _ActionsAtStart(QOverestimationCallback):
        def _on_training_start(self) -> None:
            super()._on_training_start()
            self.first_actions = self.model.predict(observations, deterministic=True)[0]

    th.manual_seed(123)  # the resumed run must take its random state from the checkpoint, not from here
    resume = ResumableTraining(folder, CHECKPOINT_FREQ, keep=1)
    probe = _ActionsAtStart(eval_freq=200)
    # in place of the fixture's callback that stopped it: a checkpoint restores the callbacks of the same list
    model = legacy_model(TD2GNThesis).learn(600, callback=[resume, probe, _GoOn()])
    assert resume.resumed_from == CHECKPOINT_FREQ
    assert model.num_timesteps == 600 and model.replay_buffer.size() == 600
    assert np.array_equal(probe.first_actions, saved.predict(observations, deterministic=True)[0])
    # Resumed into a model of today's defaults (other learning rate and tau, a GroupNorm actor): refused, not mixed.
    other = tmp_path / "other"
    shutil.copytree(DATA / "legacy_checkpoint", other)
    refused = r"learning_rate 0\.0003 there, 0\.001 here; tau 0\.005 there, 0\.02 here.*'actor_norm'\] None there"
    with pytest.raises(ValueError, match=refused):
        legacy_model().learn(600, callback=[ResumableTraining(other, CHECKPOINT_FREQ, keep=1), _GoOn()])
