# Shared by the tests adapted from rl_zoo3 2.9.2 (Copyright (c) 2019 Antonin Raffin, MIT licence: see
# LICENSE-rl-baselines3-zoo in this folder).
# sb3_stabq: the zoo's tests call `python train.py` / `python enjoy.py` from the zoo's repository; ours call the
# installed zoo's modules, which register our algorithms through the package's start-up hook, with one thread.
import os
import shlex
import subprocess
import sys

ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
TRAIN = f"{sys.executable} -m rl_zoo3.train"
ENJOY = f"{sys.executable} -m rl_zoo3.enjoy"
# sb3_stabq: small networks, an early start of learning and eager updates keep the 100-step runs short
SMALL = "policy_kwargs:'dict(net_arch=[32, 32])' learning_starts:50"


def call(cmd: str) -> int:
    return subprocess.call(shlex.split(cmd), env=ENV, stdout=subprocess.DEVNULL)


def _assert_eq(left, right):
    assert left == right, f"{left} != {right}"
