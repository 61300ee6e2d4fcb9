"""The checkpoint store (sb3_stabq.infra.checkpoint): atomic, checked, and the replay buffer appended, not rewritten."""

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer

from sb3_stabq.infra.checkpoint import CheckpointError, CheckpointStore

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


def _fill_episodes(buffer, rows, seed=0, episode=4):
    """Rows as an agent adds them: each next observation is the next row's observation, but at an episode's end
    (every ``episode`` rows, the environments one row apart), where it is the terminal one."""
    rng = np.random.default_rng(seed)
    n, shape = buffer.n_envs, buffer.obs_shape
    obs = rng.normal(size=(n, *shape))
    for t in range(rows):
        next_obs = rng.normal(size=(n, *shape))
        done = (t + np.arange(n)) % episode == episode - 1
        after = np.where(done[:, None], rng.normal(size=(n, *shape)), next_obs)  # the reset observation after a done
        buffer.add(obs, next_obs, rng.normal(size=(n, 2)), rng.normal(size=n), done, [{}] * n)
        obs = after


def _write(text):
    def write(folder):
        (folder / "model.bin").write_bytes(text.encode())

    return write


def _same(a, b):
    assert (a.pos, a.full) == (b.pos, b.full)
    names = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
    for name in (name for name in names if getattr(a, name, None) is not None):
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


@pytest.mark.parametrize("n_envs", [1, 2])
def test_chunks_leave_out_the_next_observations_that_the_next_row_holds(tmp_path, n_envs):
    buffer = ReplayBuffer(64 * n_envs, OBS, ACT, n_envs=n_envs)  # 64 rows (SB3 divides the size by n_envs)
    _fill_episodes(buffer, 40)
    buffer.next_observations[9, 0, 0] = -0.0  # equal (==) to a 0.0 next row, but not the same bits
    buffer.observations[10, 0, 0] = 0.0
    store = CheckpointStore(tmp_path)
    store.save(40, _write("a"), buffer, 40)
    _fill_episodes(buffer, 30, seed=1)  # wraps around the ring
    store.save(70, _write("b"), buffer, 70)
    restored = ReplayBuffer(64 * n_envs, OBS, ACT, n_envs=n_envs)
    store.latest().restore_buffer(restored)
    _same(buffer, restored)
    assert np.signbit(restored.next_observations[9, 0, 0])
    with np.load(tmp_path / "buffer" / "rows_0_40_0.npz") as chunk:
        assert "next_observations" not in chunk
        kept = chunk["next_observations@rows"]
    # one episode end in 4 rows (any environment's), the -0.0 row, and the chunk's last row
    ends = {t for t in range(40) for e in range(n_envs) if (t + e) % 4 == 3}
    assert set(kept.tolist()) == ends | {9, 39}


def test_repack_rewrites_full_chunks_and_the_buffer_is_the_same(tmp_path, monkeypatch):
    import sb3_stabq.infra.checkpoint as checkpoint

    wide = spaces.Box(-1, 1, (50,))  # rows large enough that leaving some out outweighs the npz's added members
    buffer = ReplayBuffer(100, wide, ACT)
    store = CheckpointStore(tmp_path, keep=2)
    with monkeypatch.context() as patch:
        patch.setattr(checkpoint, "_encode_chunk", dict)  # chunks as written before they were encoded
        _fill_episodes(buffer, 30)
        store.save(30, _write("a"), buffer, 30)
        _fill_episodes(buffer, 30, seed=1)
        store.save(60, _write("b"), buffer, 60)
    full = {p.name: p.stat().st_size for p in (tmp_path / "buffer").iterdir()}
    saved = store.repack()
    packed = {p.name: p.stat().st_size for p in (tmp_path / "buffer").iterdir()}
    assert sorted(packed) == sorted(name.removesuffix(".npz") + "_packed.npz" for name in full)
    assert saved == sum(full.values()) - sum(packed.values()) > 0
    assert store.repack() == 0  # nothing left to repack
    for checkpoint_ in store.intact():  # every checkpoint, not only the newest, reads back whole
        restored = ReplayBuffer(100, wide, ACT)
        checkpoint_.restore_buffer(restored)
        assert np.array_equal(restored.next_observations[: checkpoint_.rows], buffer.next_observations[: checkpoint_.rows])
    _fill_episodes(buffer, 10, seed=2)
    store.save(70, _write("c"), buffer, 70)  # appending to a repacked checkpoint
    restored = ReplayBuffer(100, wide, ACT)
    store.latest().restore_buffer(restored)
    _same(buffer, restored)


def test_repack_checkpoints_command_finds_the_runs_checkpoints(tmp_path, monkeypatch, capsys):
    import sb3_stabq.infra.checkpoint as checkpoint
    from sb3_stabq.cli import main

    buffer = ReplayBuffer(100, spaces.Box(-1, 1, (50,)), ACT)
    store = CheckpointStore(tmp_path / "runs" / "Env" / "A" / "seed_0" / "checkpoints")
    _fill_episodes(buffer, 30)
    with monkeypatch.context() as patch:
        patch.setattr(checkpoint, "_encode_chunk", dict)
        store.save(30, _write("a"), buffer, 30)
    main(["repack-checkpoints", str(tmp_path)])  # a results folder: every run's checkpoints under it
    assert f"{store.root}: " in capsys.readouterr().out
    assert [p.name for p in (store.root / "buffer").iterdir()] == ["rows_0_30_0_packed.npz"]
    with pytest.raises(SystemExit) as exit_info:
        main(["repack-checkpoints", str(tmp_path / "nowhere")])
    assert exit_info.value.code == 2 and "does not exist" in capsys.readouterr().err
