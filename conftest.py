"""Test-session settings shared by ``tests/`` and the notebooks that ``--nbmake`` executes."""

import os

import pytest


def pytest_configure(config):
    # The notebooks' kernels inherit this environment: train at a tiny budget, on one thread (two workers share
    # two cores; a kernel's default two-thread torch next to them runs about ten times slower).
    os.environ.setdefault("SB3_STABQ_NOTEBOOK_SCALE", "0.03")
    os.environ.setdefault("OMP_NUM_THREADS", "1")


TIERS = ("learning", "integration", "conformance")


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects by these markers
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.suffix == ".ipynb":  # nbmake runs each notebook in a kernel process of its own
            item.add_marker("integration")
    # Longest first (the learning checks take minutes, the integration tests tens of seconds, the rest seconds), and
    # `--maxschedchunk=1` (pyproject.toml) hands a worker one more test whenever it is down to one: the two workers
    # end together. (xdist's default first hands each worker a contiguous quarter of the list, which gave one worker
    # every learning check and integration test: 1926 of the 2266 core-seconds.)
    items.sort(key=lambda item: [item.get_closest_marker(tier) is None for tier in TIERS])
