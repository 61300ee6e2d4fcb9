"""Test-session settings shared by ``tests/`` and the notebooks that ``--nbmake`` executes."""

import os


def pytest_configure(config):
    # The notebooks' kernels inherit this environment: train at a tiny budget, on one thread (two workers share
    # two cores; a kernel's default two-thread torch next to them runs about ten times slower).
    os.environ.setdefault("SB3_STABQ_NOTEBOOK_SCALE", "0.03")
    os.environ.setdefault("OMP_NUM_THREADS", "1")


# Files whose tests start training subprocesses (10 s to 2 minutes each, against about a second for most tests).
SUBPROCESS_HEAVY = ("test_bench.py", "test_tune_alpha.py", "test_zoo.py", "test_enjoy.py", "test_memory.py", ".ipynb")


def pytest_collection_modifyitems(config, items):
    # Longest first (the learning checks take minutes, then the tests that train in subprocesses), so that the two
    # workers of `-n auto` end together instead of one waiting for the other's last long test.
    items.sort(key=lambda item: (item.get_closest_marker("learning") is None, not item.path.name.endswith(SUBPROCESS_HEAVY)))
