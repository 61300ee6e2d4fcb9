"""Memory does not grow with the number of updates (issue 10; benchmarks/results/memory.md).

The bug these tests catch: the EMA target update ran in grad mode, so every update recorded a LerpBackward
node on each target parameter, chained to the previous one. The heap in use grew about 3 KB per update and,
interleaved with the update's large temporaries, fragmented glibc's heap by up to a GB per 1000 updates.
"""

import json
import subprocess
import sys

import pytest

from sb3_stabq import AQL, TD2GN, SACLite
from sb3_stabq.infra.memory import heap_mb, rss_mb

SMALL = dict(learning_starts=50, batch_size=32, buffer_size=2_000, policy_kwargs=dict(net_arch=[32, 32], norm_groups=4))
ALGORITHMS = {
    "td2gn": lambda: TD2GN("MlpPolicy", "Pendulum-v1", **SMALL),
    "aql": lambda: AQL("MlpPolicy", "Pendulum-v1", asymmetry=0.6, **SMALL),
    "saclite": lambda: SACLite("MlpPolicy", "Pendulum-v1", **SMALL),
    "saclite-cnf": lambda: SACLite("CNFPolicy", "Pendulum-v1", **SMALL),
    "saclite-vql": lambda: SACLite("VQLPolicy", "Pendulum-v1", **SMALL),
}


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_target_critic_stays_a_leaf_without_autograd_history(name):
    model = ALGORITHMS[name]()
    model.learn(80)  # 30 updates, each with a target update
    assert model._n_updates == 30
    for param in model.critic_target.parameters():
        assert param.grad_fn is None and param.is_leaf and not param.requires_grad


def test_readings_are_plausible():
    rss = rss_mb()
    assert 10 < rss < 24 * 1024
    heap = heap_mb()
    if heap:  # glibc
        assert 0 < heap["heap_in_use"] <= heap["heap_held"]


# A fresh process: TD2GN with its defaults ([256, 256], GroupNorm(16), buffer 1e6) on walker-walk, updates
# interleaved with environment steps. Measured at 1000 -> 3000 steps: heap in use +0.0 MB, RSS +1 MB after the
# fix; with the fix reverted, heap in use +6.4 MB (3.2 KB per update) and RSS +2.0 GB in one run.
_WALKER = """
import json, torch
torch.set_num_threads(1)
import gymnasium as gym
import sb3_stabq.envs
from sb3_stabq import TD2GN
from sb3_stabq.infra.memory import heap_mb, rss_mb
sb3_stabq.envs.register_optional_envs()
env = sb3_stabq.envs.FlattenFloat32Observation(gym.make("dm_control/walker-walk-v0"))
model = TD2GN("MlpPolicy", env, learning_starts=500, seed=0)
model.learn(1000)
before = {"rss": rss_mb(), **heap_mb()}
model.learn(2000, reset_num_timesteps=False)
print(json.dumps({"before": before, "after": {"rss": rss_mb(), **heap_mb()}}))
"""


@pytest.mark.integration
def test_walker_walk_memory_does_not_grow_with_updates():
    pytest.importorskip("shimmy")
    result = subprocess.run([sys.executable, "-c", _WALKER], capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    readings = json.loads(result.stdout.strip().splitlines()[-1])
    before, after = readings["before"], readings["after"]
    print(readings)
    # The replay buffer fills about 0.5 MB of pages in 2000 steps; the bound leaves room for a noisy machine.
    assert after["rss"] - before["rss"] < 64, readings
    if "heap_in_use" in before:
        assert after["heap_in_use"] - before["heap_in_use"] < 1.0, readings  # the bug: +6.4 MB
        assert after["heap_held"] - before["heap_held"] < 32, readings
