# Adapted from stable-baselines3 2.9.2 (Copyright (c) 2019 Antonin Raffin, MIT licence, see
# LICENSE-stable-baselines3): its pyproject.toml registers the ``expensive`` marker used by test_save_load.py.


def pytest_configure(config):
    config.addinivalue_line("markers", "expensive: marks tests as expensive (deselect with '-m \"not expensive\"')")
