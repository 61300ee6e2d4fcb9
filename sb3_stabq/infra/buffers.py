"""Replay buffers that hold float64 observations (MuJoCo's) as float32, the precision the networks compute in."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer


def store_observations_as_float32(buffer: ReplayBuffer | DictReplayBuffer | None) -> None:
    """
    Replace the float64 observation arrays of an empty SB3 ``ReplayBuffer`` or ``DictReplayBuffer`` (one created by
    ``_setup_model``, not a subclass such as HER's) with float32 ones: the rows take half the memory and half the
    checkpoint, and training is the same to the bit, because the policy casts every sampled batch to float32 either
    way (SB3's ``preprocess_obs``), and NumPy's cast on storing rounds as torch's on reading. Anything else is left
    as SB3 made it.
    """
    if type(buffer) not in (ReplayBuffer, DictReplayBuffer) or buffer.size() > 0:  # type: ignore[union-attr]
        return
    names = ["observations"] if getattr(buffer, "optimize_memory_usage", False) else ["observations", "next_observations"]
    for name in names:
        arrays = getattr(buffer, name)
        if isinstance(arrays, dict):
            for key, array in arrays.items():
                if array.dtype == np.float64:
                    arrays[key] = np.zeros(array.shape, dtype=np.float32)
        elif arrays.dtype == np.float64:
            setattr(buffer, name, np.zeros(arrays.shape, dtype=np.float32))
