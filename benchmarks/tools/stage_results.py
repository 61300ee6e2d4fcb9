"""Stage a results folder for the commit at a work session's stop: its records, and of each unfinished run only the
checkpoint it resumes from, without its copy of the best model.

    python benchmarks/tools/stage_results.py benchmarks/results/SUITE [--since REV]

First ``git add`` stages the folder as ``.gitignore`` allows: run records, logs, evaluations, Monitor files, and the
removal of what a run deleted (a finished run's checkpoints); no models, run locks or checkpoints. Then, in each run's
``checkpoints/`` folder, the newest intact checkpoint (the one a resume reads, ``CheckpointStore.latest``) and the
replay-buffer chunks its manifest lists are added with force, and every other checkpoint file the index holds (an
older step, a chunk no longer listed) is taken out of the index.

A checkpoint holds a copy of each EvalCallback's best model (``0_best_model.zip``), which a resume puts back as
``best_model.zip``. The repository keeps no best model of any run (``*.zip`` is ignored), so that copy is not
committed: it is taken out of the checkpoint's manifest on disk (the file stays, and a resume here still restores
it), and a clone resumes the run from the model, buffer and state alone, training as it would have. Its
``best_model.zip`` then reappears at the next evaluation better than the best so far (whose score the state keeps).

It prints what the staged change adds and removes, in bytes, and with ``--since REV`` what the commits since REV add
and remove as well. A checkpoint counts twice in that sum when one commit adds it and a later one removes it again: a
run checkpoint committed once, at the stop, costs what the checkpoint weighs (a CrossQ checkpoint about 27 MB, the
model with its optimizer; the best model would double it); one committed at every commit of the way costs that many
times as much.

With ``--since`` it also prints the size of those diffs written out as text (``git log -p --binary``: a binary file
in base85, about 1.25 times its compressed size), which is what a stop's limit counts: a stop may submit at most
``STOP_LIMIT_MIB`` of diffs, and a stop over it lands none of its commits. It warns when the total passes that limit.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from sb3_stabq.infra.checkpoint import MANIFEST, Checkpoint, CheckpointStore, replace_manifest
from sb3_stabq.infra.resume import BEST_MODEL

NO_BLOB = "0" * 40
STOP_LIMIT_MIB = 256  # the most diff text one stop may submit (the workplace's limit)


def _git(root: Path, *args: str, stdin: str | None = None) -> str:
    done = subprocess.run(["git", "-C", str(root), *args], input=stdin, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"git {' '.join(args)} failed: {done.stderr.strip()}")
    return done.stdout


def unlist_best_models(checkpoint: Checkpoint) -> None:
    """Take the copies of best models out of ``checkpoint``'s manifest (the files stay on disk)."""
    files = checkpoint.manifest["files"]
    kept = {name: digest for name, digest in files.items() if not name.endswith(f"_{BEST_MODEL}")}
    if kept != files:
        checkpoint.manifest = {**checkpoint.manifest, "files": kept}
        replace_manifest(checkpoint.path, checkpoint.manifest)


def checkpoint_files(checkpoints: Path) -> list[Path]:
    """The files a run resumes from: its newest intact checkpoint's manifest, the files it lists (once the best
    models are unlisted) and the buffer chunks it lists (none if the folder holds no checkpoint). Raises
    ``CheckpointError`` if it holds checkpoints but none is intact."""
    latest = CheckpointStore(checkpoints).latest()
    if latest is None:
        return []
    unlist_best_models(latest)
    files = [latest.path / MANIFEST] + [latest.path / name for name in sorted(latest.manifest["files"])]
    return files + [checkpoints / "buffer" / chunk["file"] for chunk in latest.manifest["buffer_chunks"]]


def stage(results: Path) -> list[Path]:
    """Stage ``results`` (see the module's docstring); the checkpoint files now in the index, relative to the repo."""
    results = results.resolve()
    root = Path(_git(results, "rev-parse", "--show-toplevel").strip())
    _git(root, "add", "--", str(results))
    kept: list[Path] = []
    for checkpoints in sorted(p for p in results.rglob("checkpoints") if p.is_dir()):
        kept += [f.relative_to(root) for f in checkpoint_files(checkpoints)]
    if kept:
        _git(root, "add", "--force", "--", *map(str, kept))
    resumed_from = set(kept)
    tracked = [Path(p) for p in _git(root, "ls-files", "-z", "--", str(results)).split("\0") if p]
    stale = [str(path) for path in tracked if "checkpoints" in path.parts and path not in resumed_from]
    if stale:
        _git(root, "rm", "--cached", "--quiet", "--", *stale)
    return kept


def _blob_sizes(root: Path, blobs: set[str]) -> dict[str, int]:
    blobs = blobs - {NO_BLOB}
    if not blobs:
        return {}
    lines = _git(root, "cat-file", "--batch-check=%(objectname) %(objectsize)", stdin="\n".join(sorted(blobs)) + "\n")
    return {name: int(size) for name, size in (line.split() for line in lines.splitlines())}


def added_and_removed(root: Path, raw: str) -> tuple[int, int]:
    """The bytes that the changes of ``git ... --raw --no-abbrev`` output add (new contents) and remove (old ones)."""
    changes = [line.split("\t")[0].split() for line in raw.splitlines() if line.startswith(":")]
    sizes = _blob_sizes(root, {c[2] for c in changes} | {c[3] for c in changes})
    return sum(sizes.get(c[3], 0) for c in changes), sum(sizes.get(c[2], 0) for c in changes)


def diff_text_bytes(root: Path, since: str) -> int:
    """The bytes of the diffs of the commits since ``since`` and of the staged change, as ``git`` writes them out as
    text (binary files as base85 patches)."""
    committed = _git(root, "log", "-p", "--binary", "--no-renames", "--format=", f"{since}..HEAD")
    staged = _git(root, "diff", "--cached", "--binary", "--no-renames")
    return len(committed.encode()) + len(staged.encode())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a results folder, e.g. benchmarks/results/recipe_1e5")
    parser.add_argument("--since", help="also count the commits since this one (e.g. the last one that was pushed)")
    args = parser.parse_args()
    if not args.results.is_dir():
        sys.exit(f"{args.results} is not a folder: name a results folder such as benchmarks/results/recipe_1e5")
    kept = stage(args.results)
    root = Path(_git(args.results.resolve(), "rev-parse", "--show-toplevel").strip())
    print(f"checkpoint files staged: {len(kept)}")
    added, removed = added_and_removed(root, _git(root, "diff", "--cached", "--raw", "--no-abbrev", "--no-renames"))
    print(f"staged: {added / 2**20:.1f} MiB added, {removed / 2**20:.1f} MiB removed")
    if args.since:
        raw = _git(root, "log", "--raw", "--no-abbrev", "--no-renames", "--format=", f"{args.since}..HEAD")
        c_added, c_removed = added_and_removed(root, raw)
        total = added + removed + c_added + c_removed
        print(f"commits since {args.since}: {c_added / 2**20:.1f} MiB added, {c_removed / 2**20:.1f} MiB removed")
        print(f"all together, counting both: {total / 2**20:.1f} MiB")
        text = diff_text_bytes(root, args.since) / 2**20
        print(f"the same diffs as text: {text:.1f} MiB (a stop may submit at most {STOP_LIMIT_MIB} MiB)")
        if text > STOP_LIMIT_MIB:
            print(
                f"warning: over the stop's {STOP_LIMIT_MIB} MiB: none of these commits would land; stop with fewer"
                " checkpoints (commit an unfinished run's checkpoint once, at the stop) or split the work over stops"
            )


if __name__ == "__main__":
    main()
