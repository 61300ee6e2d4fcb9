# Adapted from rl_zoo3 2.9.2, tests/test_enjoy.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-rl-baselines3-zoo in this folder.
# Changes: our algorithms stand in for A2C; every change is commented with "sb3_stabq:". Left out:
# test_trained_agents (the zoo's rl-trained-agents and the Hugging Face hub; nothing is downloaded here),
# test_benchmark (it runs those agents) and the video tests (they need an X server).
import pytest

from .common import ENJOY, SMALL, TRAIN, _assert_eq, call

# sb3_stabq: the RL Zoo's own tests, end-to-end zoo runs (in this process; see common.py): the integration tier
pytestmark = pytest.mark.integration

N_STEPS = 100


# sb3_stabq: a2c -> td2gn, aql, saclite
@pytest.mark.parametrize("algo", ["td2gn", "aql", "saclite"])
def test_load(tmp_path, algo):
    env_id = "Pendulum-v1"
    # Train and save checkpoints and best model with a custom config (that changes the gravity)
    # sb3_stabq: the zoo's tests/test_config.yml is not in the sdist: the gravity through --env-kwargs
    cmd = (
        f"{TRAIN} --algo {algo} --env {env_id} -n 1000 -f {tmp_path} --env-kwargs g:9.0 "
        # Enable progress bar
        f"-params n_envs:1 {SMALL} --eval-freq 500 --save-freq 500 -P"
    )
    return_code = call(cmd)
    _assert_eq(return_code, 0)

    # Load best model
    base_cmd = f"{ENJOY} --algo {algo} --env {env_id} -n {N_STEPS} -f {tmp_path} --no-render "
    # Enable progress bar
    return_code = call(base_cmd + "--load-best -P")

    _assert_eq(return_code, 0)

    # Load checkpoint
    return_code = call(base_cmd + "--load-checkpoint 500")
    _assert_eq(return_code, 0)

    # Load last checkpoint
    return_code = call(base_cmd + "--load-last-checkpoint")
    _assert_eq(return_code, 0)
