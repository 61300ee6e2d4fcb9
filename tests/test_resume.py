"""A run with ResumableTraining continues after an interruption: number for number after a crash past a periodic
checkpoint, and with an exit status that says "resumable" after SIGTERM."""

import contextlib
import os
import signal
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_stabq import TD2GN
from sb3_stabq.infra.callbacks import QOverestimationCallback
from sb3_stabq.infra.resume import RESUMABLE_EXIT, ResumableTraining

STEPS, EVAL_FREQ, CHECKPOINT_FREQ = 1400, 200, 400  # Pendulum episodes are 200 steps


def _model(folder):
    """A run that writes its files into ``folder``, as an RL Zoo run writes into ``ENV_<n>``: the Monitor CSV of its
    training environment and the logger's progress.csv."""
    env = DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1"), filename=str(folder / "0"))])
    model = TD2GN(
        "MlpPolicy",
        env,
        learning_starts=200,
        batch_size=32,
        seed=0,
        compile_update=False,
        policy_kwargs={"net_arch": [32, 32]},
    )
    model.set_logger(configure(str(folder), ["csv"]))
    return model


def _callbacks(folder):
    """The callbacks of a zoo run: an EvalCallback that saves evaluations.npz and the best model, and a diagnostic
    with a state of its own."""
    env = DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1"))])
    env.seed(1)
    evaluations = EvalCallback(
        env, eval_freq=EVAL_FREQ, n_eval_episodes=2, log_path=str(folder), best_model_save_path=str(folder), verbose=0
    )
    return [evaluations, QOverestimationCallback(eval_freq=EVAL_FREQ, log_path=str(folder))]


class _Crash(BaseCallback):
    def __init__(self, at):
        super().__init__()
        self.at = at

    def _on_step(self):
        if self.num_timesteps == self.at:
            raise RuntimeError("killed")
        return True


def _monitor_rows(folder):
    return pd.read_csv(folder / "0.monitor.csv", skiprows=1)


def _best_parameters(folder):
    return TD2GN.load(folder / "best_model.zip").policy.parameters()


def test_a_run_resumed_after_a_crash_equals_the_uninterrupted_run(tmp_path):
    whole_dir, first_dir, second_dir = (tmp_path / name for name in ("whole", "first", "second"))
    whole, callbacks = _model(whole_dir), _callbacks(whole_dir)
    whole.learn(STEPS, callback=[*callbacks, ResumableTraining(tmp_path / "whole_checkpoints", CHECKPOINT_FREQ)])
    evaluations = callbacks[0]

    crashed = _model(first_dir)
    with pytest.raises(RuntimeError, match="killed"):
        crashed.learn(
            STEPS, callback=[*_callbacks(first_dir), ResumableTraining(tmp_path / "run", CHECKPOINT_FREQ), _Crash(1000)]
        )
    # the resumed run writes into a new folder, as the RL Zoo does on every start
    resumed, resumed_callbacks = _model(second_dir), _callbacks(second_dir)
    resume = ResumableTraining(tmp_path / "run", CHECKPOINT_FREQ)
    resumed.learn(STEPS, callback=[*resumed_callbacks, resume, _Crash(-1)])
    resumed_evaluations = resumed_callbacks[0]

    assert resume.resumed_from == 800  # the newest checkpoint before the crash at 1000
    assert resumed._num_timesteps_at_start == 800  # time/fps counts the steps of this attempt
    assert resumed.num_timesteps == STEPS and resumed._n_updates == whole._n_updates
    assert resumed_evaluations.evaluations_timesteps == list(range(EVAL_FREQ, STEPS + 1, EVAL_FREQ))
    assert np.array_equal(np.array(resumed_evaluations.evaluations_results), np.array(evaluations.evaluations_results))
    for ours, theirs in zip(resumed.policy.parameters(), whole.policy.parameters(), strict=True):
        assert th.equal(ours, theirs)
    # the new folder holds the files of the uninterrupted run: every evaluation once, every episode once
    for name in ("evaluations.npz", "q_overestimation.npz"):
        with np.load(second_dir / name) as ours, np.load(whole_dir / name) as theirs:
            assert sorted(ours) == sorted(theirs)
            assert all(np.array_equal(ours[key], theirs[key]) for key in ours)
    assert _monitor_rows(second_dir)[["r", "l"]].equals(_monitor_rows(whole_dir)[["r", "l"]])
    assert _monitor_rows(second_dir)["t"].is_monotonic_increasing
    for ours, theirs in zip(_best_parameters(second_dir), _best_parameters(whole_dir), strict=True):
        assert th.equal(ours, theirs)
    progress, whole_progress = (pd.read_csv(d / "progress.csv") for d in (second_dir, whole_dir))
    columns = [c for c in whole_progress.columns if not c.startswith("time/")]
    assert progress[columns].equals(whole_progress[columns])


@pytest.mark.integration  # an end-to-end run, crashed and resumed: 3 x 3000 dm_control steps (45 s alone)
def test_a_dm_control_run_resumes_number_for_number(tmp_path):
    """dm_control's environments (through shimmy) give a legacy ``RandomState`` as their ``np_random``; their
    resets and evaluations continue from it as from a Generator."""
    from sb3_stabq.envs import FlattenFloat32Observation, register_optional_envs

    if "shimmy" not in register_optional_envs():
        pytest.skip("needs the dmc extra")

    def make(folder=None):
        env = FlattenFloat32Observation(gym.make("dm_control/cartpole-balance-v0"))
        return DummyVecEnv([lambda: Monitor(env, filename=None if folder is None else str(folder / "0"))])

    def run(folder, checkpoints, crash_at):
        model = TD2GN("MlpPolicy", make(folder), learning_starts=300, batch_size=32, seed=0, compile_update=False,
                      policy_kwargs={"net_arch": [16, 16]})  # fmt: skip
        eval_env = make()
        eval_env.seed(1)
        evaluations = EvalCallback(eval_env, eval_freq=1000, n_eval_episodes=1, log_path=str(folder), verbose=0)
        resume = ResumableTraining(checkpoints, checkpoint_freq=500, verbose=0)
        with contextlib.suppress(RuntimeError):  # the crash of the first attempt
            model.learn(3000, callback=[evaluations, resume, _Crash(crash_at)])
        return model, evaluations, resume

    whole, whole_evaluations, _ = run(tmp_path / "whole", tmp_path / "whole_checkpoints", -1)
    run(tmp_path / "first", tmp_path / "run", 1500)  # 1000-step episodes: the checkpoint of step 1000, then a crash
    resumed, resumed_evaluations, resume = run(tmp_path / "second", tmp_path / "run", -1)
    assert resume.resumed_from == 1000 and resumed.num_timesteps == 3000
    assert resumed_evaluations.evaluations_timesteps == [1000, 2000, 3000]
    assert np.array_equal(np.array(resumed_evaluations.evaluations_results), np.array(whole_evaluations.evaluations_results))
    for ours, theirs in zip(resumed.policy.parameters(), whole.policy.parameters(), strict=True):
        assert th.equal(ours, theirs)


SCRIPT = textwrap.dedent(
    """
    import os, signal, sys
    from stable_baselines3.common.callbacks import BaseCallback
    from sb3_stabq import TD2GN
    from sb3_stabq.infra.resume import ResumableTraining

    class SignalAt(BaseCallback):
        def _on_step(self):
            if self.num_timesteps == int(sys.argv[2]):
                os.kill(os.getpid(), signal.SIGTERM)
            return True

    model = TD2GN("MlpPolicy", "Pendulum-v1", learning_starts=100, batch_size=32, seed=0, compile_update=False,
                  policy_kwargs={"net_arch": [16, 16]})
    model.learn(1000, callback=[ResumableTraining(sys.argv[1], checkpoint_freq=0), SignalAt()])
    print("finished at", model.num_timesteps)
    """
)


@pytest.mark.integration
def test_sigterm_writes_a_checkpoint_and_exits_resumable_and_the_rerun_finishes(tmp_path):
    command = [sys.executable, "-c", SCRIPT, str(tmp_path / "run")]
    first = subprocess.run([*command, "450"], capture_output=True, text=True, timeout=300)
    assert first.returncode == RESUMABLE_EXIT, first.stderr[-2000:]
    assert f"Stopped by signal {int(signal.SIGTERM)} at step 450" in first.stdout
    assert [p.name for p in (tmp_path / "run").glob("step_*")] == ["step_450"]
    second = subprocess.run([*command, "-1"], capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr[-2000:]
    assert "Resumed from step 450" in second.stdout and "finished at 1000" in second.stdout
    assert os.path.isdir(tmp_path / "run" / "step_450")


AFTER_TRAINING = textwrap.dedent(
    """
    import os, signal, sys
    from sb3_stabq import TD2GN
    from sb3_stabq.infra.resume import ResumableTraining

    model = TD2GN("MlpPolicy", "Pendulum-v1", learning_starts=100, batch_size=32, seed=0, compile_update=False,
                  policy_kwargs={"net_arch": [16, 16]})
    model.learn(300, callback=ResumableTraining(sys.argv[1], checkpoint_freq=0))
    os.kill(os.getpid(), signal.SIGTERM)  # a scheduler's signal while the finished run saves its model, as the zoo does
    model.save(os.path.join(sys.argv[1], "final"))
    print("saved", flush=True)
    os.kill(os.getpid(), signal.SIGTERM)
    print("not reached", flush=True)
    """
)


@pytest.mark.integration
def test_after_the_training_the_first_sigterm_lets_the_run_finish_and_a_second_acts(tmp_path):
    finished = subprocess.run(
        [sys.executable, "-c", AFTER_TRAINING, str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert finished.returncode == -signal.SIGTERM, finished.stderr[-2000:]
    assert f"Signal {int(signal.SIGTERM)} after the training's end" in finished.stdout
    assert "saved" in finished.stdout and "not reached" not in finished.stdout
    assert TD2GN.load(tmp_path / "final.zip").num_timesteps == 300
