"""The checkpoint store (sb3_stabq.common.checkpoint): atomic, checked, and the replay buffer appended, not rewritten."""

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer

from sb3_stabq.common.checkpoint import CheckpointError, CheckpointStore

OBS = spaces.Box(-1, 1, (3,))
ACT = spaces.Box(-1, 1, (2,))


def _fill(buffer, rows, start=0, seed=0):
    rng = np.random.default_rng(seed + start)
    n = buffer.n_envs
    for _ in range(rows):
        obs = (
            {k: rng.normal(size=(n, *s.shape)) for k, s in buffer.observation_space.spaces.items()}
            if isinstance(buffer, DictReplayBuffer)
            else rng.normal(size=(n, 3))
        )
        buffer.add(obs, obs, rng.normal(size=(n, 2)), rng.normal(size=n), rng.random(n) < 0.1, [{}] * n)


def _write(text):
    def write(folder):
        (folder / "model.bin").write_bytes(text.encode())

    return write


def _same(a, b):
    assert (a.pos, a.full) == (b.pos, b.full)
    for name in ("observations", "actions", "rewards", "dones", "timeouts"):
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, dict):
            assert all(np.array_equal(x[k], y[k]) for k in x)
        else:
            assert np.array_equal(x, y), name


@pytest.mark.parametrize("optimize_memory_usage", [False, True])
@pytest.mark.parametrize("rows", [(7, 5), (7, 20), (30, 4)])  # within the ring, wrapping around, more than its size
def test_buffer_is_rebuilt_from_appended_chunks(tmp_path, optimize_memory_usage, rows):
    kwargs = {"optimize_memory_usage": optimize_memory_usage, "handle_timeout_termination": not optimize_memory_usage}
    buffer = ReplayBuffer(16, OBS, ACT, n_envs=2, **kwargs)
    store = CheckpointStore(tmp_path)
    _fill(buffer, rows[0])
    store.save(10, _write("a"), buffer, rows[0])
    _fill(buffer, rows[1], start=rows[0])
    store.save(20, _write("b"), buffer, rows[0] + rows[1])
    restored = ReplayBuffer(16, OBS, ACT, n_envs=2, **kwargs)
    latest = store.latest()
    assert latest.step == 20 and (latest.path / "model.bin").read_text() == "b"
    latest.restore_buffer(restored)
    _same(buffer, restored)


def test_a_checkpoint_writes_only_the_rows_added_since_the_previous_one(tmp_path):
    buffer = ReplayBuffer(1000, OBS, ACT)
    store = CheckpointStore(tmp_path, keep=3)
    _fill(buffer, 300)
    first = store.save(300, _write("a"), buffer, 300)
    _fill(buffer, 50, start=300)
    second = store.save(350, _write("b"), buffer, 350)
    new = [c for c in second.manifest["buffer_chunks"] if c not in first.manifest["buffer_chunks"]]
    assert [(c["start"], c["stop"]) for c in new] == [(300, 350)]
    with np.load(tmp_path / "buffer" / new[0]["file"]) as chunk:
        assert len(chunk["observations"]) == 50


def test_dict_buffer_round_trip(tmp_path):
    space = spaces.Dict({"a": spaces.Box(-1, 1, (2,)), "b": spaces.Box(-1, 1, (4,))})
    buffer = DictReplayBuffer(12, space, ACT)
    _fill(buffer, 17)
    CheckpointStore(tmp_path).save(17, _write("a"), buffer, 17)
    restored = DictReplayBuffer(12, space, ACT)
    CheckpointStore(tmp_path).latest().restore_buffer(restored)
    _same(buffer, restored)


def test_a_damaged_newest_checkpoint_is_reported_and_the_previous_one_used(tmp_path):
    store = CheckpointStore(tmp_path)
    store.save(1, _write("old"))
    newest = store.save(2, _write("new"))
    (newest.path / "model.bin").write_bytes(b"nex")  # same size, other bytes
    with pytest.warns(RuntimeWarning, match=r"step_2 is damaged .*model.bin does not match its checksum"):
        latest = store.latest()
    assert latest.step == 1 and (latest.path / "model.bin").read_text() == "old"


def test_every_checkpoint_damaged_is_an_error_not_a_restart_from_zero(tmp_path):
    store = CheckpointStore(tmp_path)
    store.save(1, _write("only"))
    (tmp_path / "step_1" / "MANIFEST.json").write_text("{trunc")
    with pytest.warns(RuntimeWarning, match="damaged"), pytest.raises(CheckpointError, match="Move the folder away"):
        store.latest()
    assert CheckpointStore(tmp_path / "none").latest() is None  # no checkpoint at all: a fresh run


def test_a_failed_write_keeps_the_previous_checkpoint(tmp_path):
    buffer = ReplayBuffer(64, OBS, ACT)
    store = CheckpointStore(tmp_path)
    _fill(buffer, 10)
    store.save(10, _write("a"), buffer, 10)

    def crash(folder):
        (folder / "model.bin").write_bytes(b"half")
        raise OSError("disk full")

    _fill(buffer, 5, start=10)
    with pytest.raises(OSError, match="disk full"):
        store.save(15, crash, buffer, 15)
    latest = store.latest()
    assert latest.step == 10 and latest.rows == 10
    restored = ReplayBuffer(64, OBS, ACT)
    latest.restore_buffer(restored)
    assert restored.pos == 10 and np.array_equal(restored.observations[:10], buffer.observations[:10])
    store.save(15, _write("b"), buffer, 15)  # the next attempt replaces the partial folder
    assert store.latest().step == 15 and not list(tmp_path.glob("*.partial"))


def test_old_checkpoints_and_their_unlisted_chunks_are_pruned(tmp_path):
    buffer = ReplayBuffer(8, OBS, ACT)
    store = CheckpointStore(tmp_path, keep=2)
    for step in range(1, 5):
        _fill(buffer, 10, start=10 * step)  # each time more than the buffer's size: earlier chunks are superseded
        store.save(step, _write(str(step)), buffer, 10 * step)
    assert sorted(p.name for p in tmp_path.glob("step_*")) == ["step_3", "step_4"]
    listed = {c["file"] for s in store.intact() for c in s.manifest["buffer_chunks"]}
    assert {p.name for p in (tmp_path / "buffer").iterdir()} == listed
