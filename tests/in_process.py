"""Command lines run in the test's own process: a CLI's ``main()`` with its ``sys.argv`` and working directory,
giving the exit status and the output that the process would give, without its seconds of imports (torch, SB3,
rl_zoo3). Tests that are about processes (signals and kills, several workers at once, start-up hooks) start real
ones."""

from __future__ import annotations

import contextlib
import io
import os
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch as th


@dataclass
class Finished:
    returncode: int
    stdout: str
    stderr: str


def run_main(main: Callable[[], object], argv: list[str], cwd: Path | None = None) -> Finished:
    """``main()`` as the program ``argv[0]`` run with ``argv[1:]`` in ``cwd``: exit status 1 and the traceback on
    standard error for an uncaught exception, as Python gives them."""
    out, err = io.StringIO(), io.StringIO()
    saved_argv, saved_cwd, saved_threads = sys.argv, os.getcwd(), th.get_num_threads()
    sys.argv = [str(arg) for arg in argv]
    returncode = 0
    try:
        os.chdir(cwd or saved_cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main()
            except SystemExit as exit_:
                if isinstance(exit_.code, str):
                    print(exit_.code, file=sys.stderr)
                returncode = exit_.code if isinstance(exit_.code, int) else int(exit_.code is not None)
            except Exception:
                traceback.print_exc()
                returncode = 1
    finally:
        sys.argv = saved_argv
        os.chdir(saved_cwd)
        th.set_num_threads(saved_threads)
    return Finished(returncode, out.getvalue(), err.getvalue())
