"""Write time and disk use of the checkpoints of a 1M-step Humanoid-v4 run (sb3_stabq.infra.checkpoint).

A replay buffer of Humanoid-v4's spaces and 1M rows (SB3's ``ReplayBuffer``, float64 observations as the
environment gives them) is filled ``--every`` rows at a time with random transitions laid out as an agent adds them
(each next observation is the next row's observation, but at the end of an episode of ``--episode-length`` steps,
whose next observation is the terminal one); after each fill one checkpoint is written: a model file of TD2GN's
size, and the buffer rows added since the previous checkpoint. Reported: the seconds of each write, the disk use of
the checkpoint folder after each, and the time to find and check the newest checkpoint and rebuild the buffer from
it (what a resumed run does).

    python benchmarks/measure/checkpoint_cost.py --output benchmarks/results/checkpoint_cost.md
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from contenders import machine, write_report

from sb3_stabq.infra.checkpoint import CheckpointStore


def _disk_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--every", type=int, default=50_000, help="rows between checkpoints (checkpoint_freq)")
    parser.add_argument(
        "--episode-length",
        type=int,
        default=1000,
        help="steps per episode (Humanoid-v4's time limit; a falling agent's episodes are shorter)",
    )
    parser.add_argument("--folder", type=Path, default=None, help="where to write (default: a temporary folder)")
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args()

    import gymnasium as gym
    from stable_baselines3.common.buffers import ReplayBuffer

    env = gym.make("Humanoid-v4")
    buffer = ReplayBuffer(args.steps, env.observation_space, env.action_space)
    model_bytes = np.random.default_rng(0).bytes(3 * 1024 * 1024)  # about a TD2GN model with its Adam state
    rng = np.random.default_rng(0)
    rows: list[tuple[int, float, float]] = []
    following = rng.standard_normal(buffer.observations[0].shape)  # the observation the next fill starts from
    with tempfile.TemporaryDirectory(dir=args.folder) as scratch:
        store = CheckpointStore(Path(scratch) / "checkpoints")
        for end in range(args.every, args.steps + 1, args.every):
            start = end - args.every
            for name in ("observations", "actions", "rewards"):
                array = getattr(buffer, name)
                array[start:end] = rng.standard_normal(array[start:end].shape, dtype=np.float64).astype(array.dtype)
            # each next observation is the next row's (the last row's: the one the next fill starts from), but an
            # episode's last step's, a terminal observation of its own
            buffer.observations[start] = following
            following = rng.standard_normal(buffer.observations[0].shape)
            buffer.next_observations[start : end - 1] = buffer.observations[start + 1 : end]
            buffer.next_observations[end - 1] = following
            ends = np.arange(start, end)[(np.arange(start, end) + 1) % args.episode_length == 0]
            buffer.next_observations[ends] = rng.standard_normal(buffer.next_observations[ends].shape)
            buffer.pos = end % args.steps
            buffer.full = end >= args.steps
            began = time.perf_counter()
            store.save(end, lambda folder: (folder / "model.zip").write_bytes(model_bytes), buffer, end)
            seconds = time.perf_counter() - began
            rows.append((end, seconds, _disk_bytes(store.root) / 2**30))
            print(f"checkpoint at {end}: {seconds:.2f} s, {rows[-1][2]:.2f} GiB", file=sys.stderr)
        began = time.perf_counter()
        latest = store.latest()
        assert latest is not None
        restored = ReplayBuffer(args.steps, env.observation_space, env.action_space)
        latest.restore_buffer(restored)
        resume_seconds = time.perf_counter() - began
        for name in ("observations", "next_observations"):
            assert np.array_equal(getattr(restored, name), getattr(buffer, name)), name
    buffer_gib = sum(a.nbytes for a in (buffer.observations, buffer.next_observations, buffer.actions)) / 2**30
    lines = [
        "# Checkpoint cost of a 1M-step Humanoid-v4 run",
        "",
        f"Command: `python {' '.join(['benchmarks/measure/checkpoint_cost.py', *sys.argv[1:]])}`",
        "",
        f"Machine: {machine()}; the checkpoints on this machine's disk (`/tmp`).",
        "",
        f"Replay buffer: {args.steps} rows of Humanoid-v4 (376 float64 observations twice, 17 actions): about"
        f" {buffer_gib:.1f} GiB in memory; episodes of {args.episode_length} steps. A checkpoint every {args.every}"
        " rows: a 3 MiB model file and the rows added since the previous checkpoint (leaving out the next observations"
        " that the next row holds).",
        "",
        "| checkpoint at step | write s | disk use of the checkpoints, GiB |",
        "|---|---|---|",
        *(f"| {end} | {seconds:.2f} | {gib:.2f} |" for end, seconds, gib in rows),
        "",
        f"Write time: median {np.median([r[1] for r in rows]):.2f} s, first {rows[0][1]:.2f} s, last {rows[-1][1]:.2f} s,"
        f" largest {max(r[1] for r in rows):.2f} s (each checkpoint writes {args.every} rows).",
        "",
        f"Resuming (find and check the newest checkpoint with every chunk's checksum, rebuild the buffer):"
        f" {resume_seconds:.1f} s.",
    ]
    write_report(lines, args.output)


if __name__ == "__main__":
    main()
