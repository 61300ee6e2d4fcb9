# Adapted from rl_zoo3 2.9.2, tests/test_hyperparams_opt.py.
# Copyright (c) 2019 Antonin Raffin. MIT licence: see LICENSE-rl-baselines3-zoo in this folder.
# Changes: our algorithms (and samplers) stand in for the zoo's; every change is commented with "sb3_stabq:".
# Left out: scripts/parse_study.py (the zoo's repository script, not in the package).
import glob
import os

import optuna
import pytest
from optuna.trial import TrialState

from .common import TRAIN, _assert_eq, call

# sb3_stabq: the RL Zoo's own tests, end-to-end zoo runs (in this process; see common.py): the integration tier
pytestmark = pytest.mark.integration

N_STEPS = 100
N_TRIALS = 2
N_JOBS = 1

# sb3_stabq: td2gn, aql and saclite on Pendulum-v1 (the zoo: a2c/ppo on CartPole, sac/td3/tqc on Pendulum, ...)
experiments = {f"{algo}-Pendulum-v1": (algo, "Pendulum-v1") for algo in ("td2gn", "aql", "saclite")}
ONE_RUN_PER_ALGORITHM = {"td2gn": ("random", "median"), "aql": ("tpe", "halving"), "saclite": ("random", "none")}


@pytest.mark.parametrize("sampler", ["random", "tpe"])
@pytest.mark.parametrize("pruner", ["none", "halving", "median"])
@pytest.mark.parametrize("experiment", experiments.keys())
def test_optimize(tmp_path, sampler, pruner, experiment):
    algo, env_id = experiments[experiment]

    # Skip slow tests
    # sb3_stabq: one run per algorithm (the zoo: every sampler and pruner with a2c and ppo), which between them use
    # each sampler and each pruner once; the combinations themselves are Optuna's, tested by Optuna
    if (sampler, pruner) != ONE_RUN_PER_ALGORITHM[algo]:
        pytest.skip("Skipping slow tests")

    cmd = (
        f"{TRAIN} -n {N_STEPS} --algo {algo} --env {env_id} --log-folder {tmp_path} "
        f"-params policy_kwargs:'dict(net_arch=[32])' learning_starts:50 "
        f"--no-optim-plots --seed 14 --n-trials {N_TRIALS} --n-jobs {N_JOBS} "
        f"--sampler {sampler} --pruner {pruner} --n-evaluations 2 --n-startup-trials 1 -optimize"
    )
    return_code = call(cmd)
    _assert_eq(return_code, 0)


def test_optimize_log_path(tmp_path):
    # sb3_stabq: a2c on CartPole-v1 -> td2gn on Pendulum-v1
    algo, env_id = "td2gn", "Pendulum-v1"
    sampler = "random"
    pruner = "median"
    optimization_log_path = str(tmp_path / "optim_logs")

    cmd = (
        f"{TRAIN} -n {N_STEPS} --algo {algo} --env {env_id} --log-folder {tmp_path} "
        f"-params policy_kwargs:'dict(net_arch=[32])' learning_starts:50 --study-name demo --storage {tmp_path}/demo.log "
        f"--no-optim-plots --seed 14 --n-trials {N_TRIALS} --n-jobs {N_JOBS} "
        f"--sampler {sampler} --pruner {pruner} --n-evaluations 2 --n-startup-trials 1 "
        f"--optimization-log-path {optimization_log_path} -optimize"
    )
    return_code = call(cmd)
    _assert_eq(return_code, 0)

    print(optimization_log_path)
    assert os.path.isdir(optimization_log_path)
    # Log folder of the first trial
    assert os.path.isdir(os.path.join(optimization_log_path, "trial_1"))
    assert os.path.isfile(os.path.join(optimization_log_path, "trial_1", "evaluations.npz"))

    study_path = next(iter(glob.glob(str(tmp_path / algo / "report_*.pkl"))))
    print(study_path)

    # Test training using tuned hyperparameters
    cmd = (
        f"{TRAIN} -n {N_STEPS} --algo {algo} --env {env_id} --log-folder {tmp_path} "
        f"-params policy_kwargs:'dict(net_arch=[32])' learning_starts:50 --storage {tmp_path}/demo.log "
        f"--study-name demo --trial-id 1"
    )
    return_code = call(cmd)
    _assert_eq(return_code, 0)


def test_multiple_workers(tmp_path):
    study_name = "test-study"
    storage = f"sqlite:///{tmp_path}/optuna.db"
    # n trials per worker
    n_trials = 2
    # max total trials
    max_trials = 3
    # 1st worker will do 2 trials
    # 2nd worker will do 1 trial
    # 3rd worker will do nothing
    n_workers = 3
    # sb3_stabq: a2c -> td2gn
    cmd = (
        f"{TRAIN} -n 100 --algo td2gn --env Pendulum-v1 --log-folder {tmp_path} "
        "-params n_envs:1 learning_starts:50 --n-evaluations 1 "
        f"--no-optim-plots --seed 12 --n-trials {n_trials} --max-total-trials {max_trials} "
        f"--storage {storage} --study-name {study_name} --no-optim-plots  -optimize"
    )

    # Sequencial execution to avoid race conditions
    # sb3_stabq: each worker runs in this process (call), one after the other, instead of in a process of its own
    return_codes = [call(cmd) for _ in range(n_workers)]

    study = optuna.load_study(study_name=study_name, storage=storage)
    assert len(study.get_trials(states=(TrialState.COMPLETE, TrialState.PRUNED))) == max_trials

    assert return_codes == [0] * n_workers
