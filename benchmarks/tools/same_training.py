"""Check that two versions of the package train the same: before a suite's remaining runs move to another commit
(``CODE=`` of ``queue.sh``), or when a name is to keep reproducing what another name trained.

    python benchmarks/tools/same_training.py 54a87e6:td2gn .:td2gn --env HalfCheetah-v4 \
        --params "policy_kwargs:dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"
    python benchmarks/tools/same_training.py 54a87e6:td2gn .:td2gn_thesis --env Pendulum-v1   # a renamed configuration
    python benchmarks/tools/same_training.py 54a87e6:td2gn .:td2gn --first-params learning_rate:0.001   # new defaults

Each side is ``COMMIT:ALGO`` (``.`` is this checkout, as installed). Each trains one short zoo run
(``python -m sb3_stabq.zoo train``, so the zoo's hyperparameter file of that commit is read too) with the package of
its commit first on ``PYTHONPATH``, from the detached worktree ``queue.sh`` uses (``${TMPDIR:-/tmp}/sb3-stabq-code/
<commit>``, added if missing). The saved policies' parameters and buffers are then compared tensor by tensor: exit
status 0 if all are bitwise equal, 1 if any differs (each differing tensor is printed with its largest difference).
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import torch as th

REPOSITORY = Path(__file__).resolve().parents[2]


def package_path(commit: str) -> Path | None:
    """The worktree of ``commit`` (created if missing), or ``None`` for ``.`` (this checkout)."""
    if commit == ".":
        return None
    sha = subprocess.run(
        ["git", "rev-parse", "--verify", f"{commit}^{{commit}}"], cwd=REPOSITORY, capture_output=True, text=True
    )
    if sha.returncode != 0:
        raise SystemExit(f"{commit!r} is not a commit of {REPOSITORY}: {sha.stderr.strip()}")
    path = Path(os.environ.get("TMPDIR", "/tmp")) / "sb3-stabq-code" / sha.stdout.strip()
    if not path.is_dir():
        subprocess.run(["git", "worktree", "add", "--detach", str(path), sha.stdout.strip()], cwd=REPOSITORY, check=True)
    return path


def train(side: str, args: argparse.Namespace, folder: Path, extra: list[str]) -> dict[str, th.Tensor]:
    """Train one side's short run into ``folder`` (``extra``: its own zoo -params); its saved policy's state dict."""
    commit, _, algo = side.partition(":")
    if not algo:
        raise SystemExit(f"{side!r}: write each side as COMMIT:ALGO, e.g. 54a87e6:td2gn or .:td2gn")
    environment = {**os.environ, "PYTHONSAFEPATH": "1"}  # else `python -m` imports the checkout's sb3_stabq first
    path = package_path(commit)
    if path is not None:
        environment["PYTHONPATH"] = os.pathsep.join(filter(None, [str(path), environment.get("PYTHONPATH")]))
    command = [
        sys.executable, "-m", "sb3_stabq.zoo", "train", "--algo", algo, "--env", args.env, "--seed", str(args.seed),
        "-n", str(args.steps), "--eval-freq", "-1", "-f", str(folder), "--num-threads", "1",
        "-params", f"learning_starts:{args.learning_starts}", *args.params, *extra,
    ]  # fmt: skip
    finished = subprocess.run(command, cwd=REPOSITORY, env=environment, capture_output=True, text=True)
    if finished.returncode != 0:
        raise SystemExit(
            f"{side}: the run failed ({finished.returncode}):\n{finished.stdout[-2000:]}{finished.stderr[-2000:]}"
        )
    (model,) = folder.glob(f"{algo}/*_1/*.zip")
    with zipfile.ZipFile(model) as archive:
        return th.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu")


def differences(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> list[str]:
    """One line per tensor that is missing on one side, shaped differently, or not bitwise equal."""
    lines = [f"{name}: only in {'the first' if name in a else 'the second'}" for name in sorted(a.keys() ^ b.keys())]
    for name in sorted(a.keys() & b.keys()):
        if a[name].shape != b[name].shape:
            lines.append(f"{name}: shapes {tuple(a[name].shape)} and {tuple(b[name].shape)}")
        elif not th.equal(a[name], b[name]):
            lines.append(f"{name}: largest difference {float((a[name].double() - b[name].double()).abs().max()):.3g}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("first", help="COMMIT:ALGO, e.g. 54a87e6:td2gn")
    parser.add_argument("second", help="COMMIT:ALGO, e.g. .:td2gn (this checkout)")
    parser.add_argument("--env", default="HalfCheetah-v4")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--learning-starts", type=int, default=500)
    parser.add_argument("--params", nargs="*", default=[], help="zoo -params KEY:VALUE for both sides")
    parser.add_argument(
        "--first-params", nargs="*", default=[], help="zoo -params KEY:VALUE for the first side only (after --params)"
    )
    args = parser.parse_args(argv)
    sides = ((args.first, args.first_params), (args.second, []))
    with tempfile.TemporaryDirectory(prefix="same_training_") as folder:
        a, b = (train(side, args, Path(folder) / str(i), extra) for i, (side, extra) in enumerate(sides))
    lines = differences(a, b)
    print(f"{args.first} and {args.second} on {args.env} ({args.steps} steps, seed {args.seed}): {len(a)} tensors, "
          + ("all bitwise equal" if not lines else f"{len(lines)} differ"))  # fmt: skip
    for line in lines:
        print(line)
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
