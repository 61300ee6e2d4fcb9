# Adapted from stable-baselines3 2.9.2 (Copyright (c) 2019 Antonin Raffin, MIT licence, see
# LICENSE-stable-baselines3): its pyproject.toml registers the ``expensive`` marker used by test_save_load.py.
import os

import pytest

from sb3_stabq.update import off_policy


def pytest_configure(config):
    config.addinivalue_line("markers", "expensive: marks tests as expensive (deselect with '-m \"not expensive\"')")


@pytest.fixture(autouse=True)
def _compiled_update_everywhere(monkeypatch):
    """``SB3_STABQ_TEST_COMPILE_UPDATE=1``: every learn() of these tests runs the compiled update ("auto" from 0 steps)."""
    if os.environ.get("SB3_STABQ_TEST_COMPILE_UPDATE") == "1":
        monkeypatch.setattr(off_policy, "AUTO_COMPILE_MIN_STEPS", 0)
