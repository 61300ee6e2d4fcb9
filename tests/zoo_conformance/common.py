# Shared by the tests adapted from rl_zoo3 2.9.2 (Copyright (c) 2019 Antonin Raffin, MIT licence: see
# LICENSE-rl-baselines3-zoo in this folder).
# sb3_stabq: the zoo's tests call `python train.py` / `python enjoy.py` from the zoo's repository as processes; ours
# run the installed zoo's `train()` / `enjoy()` in the test's own process (the same command line, without 5 s of
# imports per call), with our algorithms registered by the package's start-up hook.
import shlex
import sys

from in_process import run_main
from rl_zoo3.enjoy import enjoy
from rl_zoo3.train import train

TRAIN = f"{sys.executable} -m rl_zoo3.train"
ENJOY = f"{sys.executable} -m rl_zoo3.enjoy"
# sb3_stabq: small networks, an early start of learning and eager updates keep the 100-step runs short
SMALL = "policy_kwargs:'dict(net_arch=[32, 32])' learning_starts:50"

ENTRY_POINTS = {"rl_zoo3.train": train, "rl_zoo3.enjoy": enjoy}


def call(cmd: str) -> int:
    """``python -m rl_zoo3.train|enjoy ...`` in this process: its exit status (its output is printed, for pytest to
    show with a failure)."""
    executable, flag, module, *args = shlex.split(cmd)
    assert (executable, flag) == (sys.executable, "-m") and module in ENTRY_POINTS, f"not a zoo command: {cmd}"
    finished = run_main(ENTRY_POINTS[module], [module, *args])
    print(finished.stdout[-3000:], finished.stderr[-3000:], sep="\n")
    return finished.returncode


def _assert_eq(left, right):
    assert left == right, f"{left} != {right}"
