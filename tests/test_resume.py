"""A run with ResumableTraining continues after an interruption: number for number after a crash past a periodic
checkpoint, and with an exit status that says "resumable" after SIGTERM."""

import os
import signal
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_stabq import TD2GN
from sb3_stabq.common.resume import RESUMABLE_EXIT, ResumableTraining

STEPS, EVAL_FREQ, CHECKPOINT_FREQ = 1400, 200, 400  # Pendulum episodes are 200 steps


def _model():
    return TD2GN(
        "MlpPolicy",
        "Pendulum-v1",
        learning_starts=200,
        batch_size=32,
        seed=0,
        compile_update=False,
        policy_kwargs={"net_arch": [32, 32]},
    )


def _eval_callback(log_path):
    env = DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1"))])
    env.seed(1)
    return EvalCallback(env, eval_freq=EVAL_FREQ, n_eval_episodes=2, log_path=str(log_path), verbose=0)


class _Crash(BaseCallback):
    def __init__(self, at):
        super().__init__()
        self.at = at

    def _on_step(self):
        if self.num_timesteps == self.at:
            raise RuntimeError("killed")
        return True


def test_a_run_resumed_after_a_crash_equals_the_uninterrupted_run(tmp_path):
    whole, evaluations = _model(), _eval_callback(tmp_path / "whole_eval")
    whole.learn(STEPS, callback=[evaluations, ResumableTraining(tmp_path / "whole", CHECKPOINT_FREQ)])

    crashed = _model()
    with pytest.raises(RuntimeError, match="killed"):
        crashed.learn(
            STEPS,
            callback=[_eval_callback(tmp_path / "eval"), ResumableTraining(tmp_path / "run", CHECKPOINT_FREQ), _Crash(1000)],
        )
    resumed, resumed_evaluations = _model(), _eval_callback(tmp_path / "eval")
    resume = ResumableTraining(tmp_path / "run", CHECKPOINT_FREQ)
    resumed.learn(STEPS, callback=[resumed_evaluations, resume, _Crash(-1)])

    assert resume.resumed_from == 800  # the newest checkpoint before the crash at 1000
    assert resumed.num_timesteps == STEPS and resumed._n_updates == whole._n_updates
    assert resumed_evaluations.evaluations_timesteps == list(range(EVAL_FREQ, STEPS + 1, EVAL_FREQ))
    assert np.array_equal(np.array(resumed_evaluations.evaluations_results), np.array(evaluations.evaluations_results))
    with np.load(tmp_path / "eval" / "evaluations.npz") as saved:  # the file holds every evaluation, each once
        assert saved["timesteps"].tolist() == resumed_evaluations.evaluations_timesteps
    for ours, theirs in zip(resumed.policy.parameters(), whole.policy.parameters(), strict=True):
        assert th.equal(ours, theirs)


SCRIPT = textwrap.dedent(
    """
    import os, signal, sys
    from stable_baselines3.common.callbacks import BaseCallback
    from sb3_stabq import TD2GN
    from sb3_stabq.common.resume import ResumableTraining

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
