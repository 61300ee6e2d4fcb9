import pytest
import torch as th


@pytest.fixture(autouse=True)
def _one_torch_thread():
    th.set_num_threads(1)
