"""Write ``tests/data/legacy_checkpoint/``: a TD2GN run on Pendulum-v1 stopped at its periodic checkpoint, written
by the package before ``sb3_stabq.common`` was split into ``networks``, ``update`` and ``infra`` (commit abdc283).
``tests/test_layout.py`` resumes it with today's code. Run from the repository root at that commit:

    python tests/data/make_legacy_checkpoint.py
"""

from pathlib import Path

import gymnasium as gym
import torch as th
from sb3_stabq.common.callbacks import QOverestimationCallback
from sb3_stabq.common.resume import ResumableTraining
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_stabq import TD2GN

FOLDER = Path(__file__).parent / "legacy_checkpoint"
CHECKPOINT_FREQ, STOP_AT = 400, 450


def legacy_model(algorithm: type[TD2GN] = TD2GN) -> TD2GN:
    """The fixture's model; today that configuration is ``TD2GNThesis`` (TD2GN's defaults then)."""
    env = DummyVecEnv([lambda: Monitor(gym.make("Pendulum-v1"))])
    return algorithm(
        "MlpPolicy", env, learning_starts=200, batch_size=16, seed=0, compile_update=False,
        policy_kwargs={"net_arch": [8, 8]},
    )  # fmt: skip


class _StopAt(BaseCallback):
    def _on_step(self) -> bool:
        return self.num_timesteps < STOP_AT


if __name__ == "__main__":
    th.set_num_threads(1)
    callbacks = [ResumableTraining(FOLDER, CHECKPOINT_FREQ, keep=1), QOverestimationCallback(eval_freq=200), _StopAt()]
    legacy_model().learn(1000, callback=callbacks)
