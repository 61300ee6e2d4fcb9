"""Checkpoints from which an interrupted run continues: written atomically, checked on reading, replay buffer appended.

Layout of a checkpoint folder (``root``)::

    buffer/rows_<a>_<b>_<part>.npz   the replay buffer rows added between two checkpoints (never rewritten)
    step_<n>/                        one checkpoint: the files its writer put there, and
    step_<n>/MANIFEST.json           their SHA-256, and the buffer chunks (with theirs) that rebuild the buffer

A checkpoint is written into ``step_<n>.partial`` and renamed into place once complete, so a crash while writing
leaves the previous checkpoints untouched; on reading, the newest checkpoint whose files all match their checksums
is used, and every newer damaged one is reported. The buffer is not rewritten whole each time: each checkpoint
appends the rows added since the previous one and lists every chunk needed to rebuild the buffer.

A chunk leaves out the next observations that equal the next row's observation (every step but an episode's last,
with one environment): they are rebuilt, bit for bit, on reading. That halves the chunks of a buffer without
``optimize_memory_usage`` (:meth:`CheckpointStore.repack` rewrites chunks written before in full).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer

MANIFEST = "MANIFEST.json"


class CheckpointError(RuntimeError):
    """Checkpoints exist but none is intact: the run cannot continue, and starting from zero would lose it."""


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _buffer_arrays(buffer: ReplayBuffer) -> dict[str, np.ndarray]:
    """The buffer's per-row arrays (first dimension ``buffer_size``), Dict observations as ``name.key``."""
    arrays: dict[str, np.ndarray] = {}
    for name, value in vars(buffer).items():
        items = value.items() if isinstance(value, dict) else [(None, value)]
        for key, array in items:
            if isinstance(array, np.ndarray) and array.ndim >= 1 and array.shape[0] == buffer.buffer_size:
                arrays[name if key is None else f"{name}.{key}"] = array
    return arrays


def _next_observation_pairs(names: list[str]) -> dict[str, str]:
    """``next_observations[.key]`` -> ``observations[.key]``, for the buffer arrays that hold both."""
    pairs = {name: name.replace("next_observations", "observations", 1) for name in names}
    return {name: obs for name, obs in pairs.items() if name.startswith("next_observations") and obs in names}


def _rows_as_bytes(rows: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(rows).view(np.uint8).reshape(len(rows), rows[0:1].nbytes)


def _encode_chunk(rows_of: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A chunk's arrays as saved: of each next-observation array, only the rows whose bytes differ from the next
    row's observation (an episode's last step), and the chunk's last row, as ``NAME@rows`` and ``NAME@values``."""
    encoded = dict(rows_of)
    for name, obs_name in _next_observation_pairs(list(rows_of)).items():
        next_obs, obs = rows_of[name], rows_of[obs_name]
        kept = np.ones(len(next_obs), dtype=bool)
        kept[:-1] = (_rows_as_bytes(next_obs[:-1]) != _rows_as_bytes(obs[1:])).any(axis=1)
        del encoded[name]
        encoded[f"{name}@rows"], encoded[f"{name}@values"] = np.flatnonzero(kept), next_obs[kept]
    return encoded


def _decode_chunk(data: Any, names: list[str]) -> dict[str, np.ndarray]:
    """The arrays of a saved chunk (``np.load``), with the next observations that :func:`_encode_chunk` left out."""
    rows_of = {name: data[name] for name in names if name in data}
    for name, obs_name in _next_observation_pairs(names).items():
        if f"{name}@rows" in data:
            obs = rows_of[obs_name]
            next_obs = np.empty_like(obs)
            next_obs[:-1] = obs[1:]
            next_obs[data[f"{name}@rows"]] = data[f"{name}@values"]
            rows_of[name] = next_obs
    return rows_of


def _ring_segments(first_row: int, end_row: int, size: int) -> list[tuple[int, int]]:
    """The ``[start, stop)`` index ranges of the ring buffer that hold rows ``first_row .. end_row - 1``."""
    first_row = max(first_row, end_row - size)
    if first_row >= end_row:
        return []
    start, stop = first_row % size, end_row % size or size
    return [(start, stop)] if start < stop else [(start, size), (0, stop)]


def replace_manifest(folder: Path, manifest: dict[str, Any]) -> None:
    """Replace the manifest of the checkpoint in ``folder`` atomically (written beside it, then renamed over it)."""
    partial = folder / f"{MANIFEST}.partial"
    partial.write_text(json.dumps(manifest, indent=1))
    os.replace(partial, folder / MANIFEST)


@dataclasses.dataclass
class Checkpoint:
    """An intact checkpoint: its folder, the step it was written at, and its manifest."""

    path: Path
    step: int
    manifest: dict[str, Any]

    @property
    def rows(self) -> int:
        """Rows added to the replay buffer before it was written."""
        return int(self.manifest.get("buffer_rows", 0))

    def restore_buffer(self, buffer: ReplayBuffer) -> None:
        """Write the saved rows back into ``buffer`` (of the same size and spaces) and set its position."""
        arrays = _buffer_arrays(buffer)
        for chunk in self.manifest["buffer_chunks"]:
            start = chunk["start"]
            with np.load(self.path.parent / "buffer" / chunk["file"]) as data:
                for name, rows in _decode_chunk(data, list(arrays)).items():
                    arrays[name][start : start + len(rows)] = rows
        buffer.pos = self.rows % buffer.buffer_size
        buffer.full = self.rows >= buffer.buffer_size


class CheckpointStore:
    """
    The checkpoints of one run in folder ``root``.

    :param root: the folder (created when the first checkpoint is written)
    :param keep: how many intact checkpoints to keep (the older ones are deleted after a new one is in place)
    """

    def __init__(self, root: str | os.PathLike, keep: int = 2) -> None:
        if keep < 1:
            raise ValueError(f"keep={keep}: keep at least the newest checkpoint")
        self.root = Path(root)
        self.keep = keep

    def _folders(self) -> list[tuple[int, Path]]:
        if not self.root.is_dir():
            return []
        found = []
        for path in self.root.glob("step_*"):
            suffix = path.name.removeprefix("step_")
            if path.is_dir() and suffix.isdigit():
                found.append((int(suffix), path))
        return sorted(found, reverse=True)

    def _check(self, step: int, path: Path, chunks: bool = True) -> Checkpoint:
        """The checkpoint in ``path`` if its manifest and every file it lists are intact (the buffer chunks too, if
        ``chunks``); ``ValueError`` otherwise."""
        try:
            manifest = json.loads((path / MANIFEST).read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise ValueError(f"its manifest cannot be read ({error})") from None
        listed = [(path / name, digest) for name, digest in manifest["files"].items()]
        if chunks:
            listed += [(self.root / "buffer" / c["file"], c["sha256"]) for c in manifest["buffer_chunks"]]
        for file, digest in listed:
            if not file.is_file():
                raise ValueError(f"{file} is missing")
            if _sha256(file) != digest:
                raise ValueError(f"{file} does not match its checksum")
        return Checkpoint(path, step, manifest)

    def intact(self, chunks: bool = True) -> Iterator[Checkpoint]:
        """The intact checkpoints, newest first; each damaged one is reported with a warning and skipped.

        :param chunks: also check the buffer chunks (reading the whole buffer); ``save`` skips that for the checkpoint
            it appends to, and a damaged chunk is then found when a run resumes
        """
        for step, path in self._folders():
            try:
                yield self._check(step, path, chunks)
            except ValueError as damage:
                warnings.warn(f"checkpoint {path} is damaged ({damage}); using an older one", RuntimeWarning, stacklevel=2)

    def latest(self) -> Checkpoint | None:
        """The newest intact checkpoint; ``None`` if there is none at all. Raises :class:`CheckpointError` if there
        are checkpoints but none is intact."""
        newest = next(self.intact(), None)
        if newest is None and self._folders():
            raise CheckpointError(
                f"every checkpoint in {self.root} is damaged (see the warnings): the run cannot resume from them. Move "
                "the folder away to start the run again from step 0."
            )
        return newest

    def save(
        self,
        step: int,
        write: Callable[[Path], None],
        buffer: ReplayBuffer | None = None,
        buffer_rows: int = 0,
    ) -> Checkpoint:
        """
        Write the checkpoint of ``step``: ``write(folder)`` puts its files into a new folder; then the buffer rows
        added since the newest intact checkpoint are appended, the manifest is written, and the folder is renamed
        into place. Older checkpoints beyond ``keep`` are deleted afterwards, with the chunks no one lists any more.

        :param buffer: the replay buffer, or ``None``
        :param buffer_rows: rows added to the buffer so far (one per ``add()`` call, of ``n_envs`` transitions)
        """
        previous = next(self.intact(chunks=False), None)
        final = self.root / f"step_{step}"
        partial = self.root / f"step_{step}.partial"
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        write(partial)
        files = {p.name: _sha256(p) for p in sorted(partial.iterdir()) if p.is_file()}
        chunks = self._append_buffer(buffer, previous, buffer_rows) if buffer is not None else []
        manifest = {"step": step, "files": files, "buffer_rows": buffer_rows, "buffer_chunks": chunks}
        (partial / MANIFEST).write_text(json.dumps(manifest, indent=1))
        if final.exists():  # the same step again (a run stopped right after a checkpoint): replace it
            shutil.rmtree(final)
        os.replace(partial, final)
        self._prune()
        return Checkpoint(final, step, manifest)

    def _append_buffer(self, buffer: ReplayBuffer, previous: Checkpoint | None, rows: int) -> list[dict[str, Any]]:
        size = buffer.buffer_size
        earlier = previous.manifest["buffer_chunks"] if previous is not None and previous.rows <= rows else []
        since = previous.rows if previous is not None and earlier else 0
        if rows - since >= size:  # the whole buffer was rewritten since: the earlier chunks are all superseded
            earlier = []
        segments = _ring_segments(since, rows, size)
        if buffer.optimize_memory_usage and rows > 0:  # add() also wrote the next observation into the next slot
            segments.append((rows % size, rows % size + 1))
        (self.root / "buffer").mkdir(parents=True, exist_ok=True)
        arrays = _buffer_arrays(buffer)
        chunks = list(earlier)
        for part, (start, stop) in enumerate(segments):
            name = f"rows_{since}_{rows}_{part}.npz"
            rows_of = {key: array[start:stop] for key, array in arrays.items()}
            chunks.append({"file": name, "start": start, "stop": stop, "sha256": self._write_chunk(name, rows_of)})
        return chunks

    def _write_chunk(self, name: str, rows_of: dict[str, np.ndarray]) -> str:
        """Write the chunk ``buffer/<name>`` atomically (encoded, :func:`_encode_chunk`); its SHA-256."""
        folder = self.root / "buffer"
        partial = folder / f"{name}.partial.npz"
        np.savez(partial, **_encode_chunk(rows_of))  # type: ignore[arg-type]  # (numpy's stub reads a key as allow_pickle)
        os.replace(partial, folder / name)
        return _sha256(folder / name)

    def repack(self) -> int:
        """Rewrite the chunks written in full (before chunks left out the next observations) in the encoded form,
        under new names, and point every manifest at them; returns the bytes saved. Each manifest is replaced
        atomically and a chunk is deleted only once no manifest lists it, so an interrupted repack loses nothing."""
        folder, saved, renamed = self.root / "buffer", 0, {}
        for checkpoint in list(self.intact()):
            for chunk in checkpoint.manifest["buffer_chunks"]:
                if chunk["file"] in renamed:
                    continue
                with np.load(folder / chunk["file"]) as data:
                    names = list(data.keys())
                    if not _next_observation_pairs(names):
                        continue
                    rows_of = {name: data[name] for name in names}
                new_name = chunk["file"].removesuffix(".npz") + "_packed.npz"
                renamed[chunk["file"]] = {**chunk, "file": new_name, "sha256": self._write_chunk(new_name, rows_of)}
                saved += (folder / chunk["file"]).stat().st_size - (folder / new_name).stat().st_size
        for _, path in self._folders():
            try:
                manifest = json.loads((path / MANIFEST).read_text())
            except (OSError, json.JSONDecodeError):
                continue  # a damaged checkpoint, never used
            manifest["buffer_chunks"] = [renamed.get(chunk["file"], chunk) for chunk in manifest["buffer_chunks"]]
            replace_manifest(path, manifest)
        for old in renamed:
            (folder / old).unlink()
        return saved

    def _prune(self) -> None:
        kept, listed = 0, set()
        for _, path in self._folders():
            if kept < self.keep:
                try:
                    listed |= {c["file"] for c in self._check(0, path, chunks=False).manifest["buffer_chunks"]}
                    kept += 1
                    continue
                except ValueError:
                    pass  # a damaged checkpoint is kept for inspection, and does not count
            else:
                shutil.rmtree(path, ignore_errors=True)
        for chunk in (self.root / "buffer").glob("*.npz"):
            if chunk.name not in listed:
                chunk.unlink()
