"""Steps per second of sb3-contrib CrossQ on HalfCheetah-v4, one thread, 300 steps after 150 of warm-up (learning from
step 100): its defaults (critic [1024, 1024]) against the RL Zoo's MuJoCo entry (critic [2048, 2048], lr 1e-3,
policy_delay 3). zoo_configs/recipe_1e5.yml chose CrossQ's hyperparameters by these rates (a run must fit in 3 hours
here). Run on quiet cores:

    python benchmarks/measure/crossq_rate.py
"""

import time

import torch as th
from sb3_contrib import CrossQ


def rate(**kwargs) -> float:
    model = CrossQ("MlpPolicy", "HalfCheetah-v4", learning_starts=100, seed=0, **kwargs)
    model.learn(150)
    start = time.time()
    model.learn(300, reset_num_timesteps=False)
    return 300 / (time.time() - start)


if __name__ == "__main__":
    th.set_num_threads(1)
    defaults = rate()
    print(f"CrossQ defaults (critic [1024, 1024]): {defaults:.1f} steps/s, {1e5 / defaults / 3600:.1f} h per 1e5 steps")
    zoo = rate(learning_rate=1e-3, policy_delay=3, policy_kwargs={"net_arch": {"pi": [256, 256], "qf": [2048, 2048]}})
    print(f"CrossQ zoo MuJoCo entry (critic [2048, 2048]): {zoo:.1f} steps/s, {1e5 / zoo / 3600:.1f} h per 1e5 steps")
