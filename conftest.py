"""Test-session settings shared by ``tests/`` and the notebooks that ``--nbmake`` executes."""

import os


def pytest_configure(config):
    # The notebooks train at a tiny budget under pytest (their kernels inherit this environment).
    os.environ.setdefault("SB3_STABQ_NOTEBOOK_SCALE", "0.03")
