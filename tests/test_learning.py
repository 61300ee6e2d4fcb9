"""Learning checks: each trains an agent on Pendulum-v1 and asserts the evaluated return (minutes each).

They train with the compiled update (``compile_update=True``), about twice as fast as the eager one at this budget;
it runs the same update functions, and ``tests/test_compiled_update.py`` checks it against the eager update step by
step. ``compile_update="auto"`` (the default) would run these 5k-step ``learn()`` calls eagerly."""

import pytest
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_stabq import AQL, TD2GN, SACLite, TD2GNThesis
from sb3_stabq.update.precision import native_bf16

# where bfloat16 is emulated, its 4000 updates would take about 10x fp32's (benchmarks/results/bf16_update.md)
NATIVE_BF16 = pytest.mark.skipif(not native_bf16(th.device("cpu")), reason="this CPU has no native bfloat16")

# 4000 updates after the 1000 random steps; `pytest -m learning -rP` prints what each check scored: td2gn -133.5 and
# aql-0.6 -133.2 (the defaults of recipe_1e5: lr 1e-3, tau 0.02, a GroupNorm actor); with the thesis' configuration
# (before that change) td2gn -134.7, aql-0.6 -134.5 and the no-target-network variant -135.7. Without a target network
# Pendulum at this budget fails on some seed in every configuration (benchmarks/results/no_target_network_actor.md:
# the GroupNorm actor on seeds 0 and 1, TD2GNThesis on seed 2); the check is the thesis' noTN of fig. 3.4 on seed 0,
# the seed of every check here. SACLite at its defaults (the same levers, saclite_recipe_1e5): saclite -150.1,
# saclite-cnf -154.0, saclite-vql -141.5; with the thesis' configuration -135.8, -135.7, -138.2. 5k costs 4/7 of 8k's
# updates.
PENDULUM_STEPS = 5_000
PENDULUM_THRESHOLD = -400.0  # a random policy scores about -1200
IMPROVED_ON_RANDOM = -800.0


@pytest.mark.learning
@pytest.mark.parametrize(
    ("algo", "kwargs"),
    [
        (TD2GN, {}),
        pytest.param(TD2GN, {"precision": "bf16"}, marks=NATIVE_BF16),
        (TD2GNThesis, {"tau": 1.0}),
        (AQL, {"asymmetry": 0.6}),
        (SACLite, {}),
        (SACLite, {"policy": "CNFPolicy"}),
        (SACLite, {"policy": "VQLPolicy"}),
    ],
    ids=["td2gn", "td2gn-bf16", "td2gn-thesis-no-target-network", "aql-0.6", "saclite", "saclite-cnf", "saclite-vql"],
)
def test_learns_pendulum(algo, kwargs):
    kwargs = {"policy": "MlpPolicy", **kwargs}
    model = algo(env="Pendulum-v1", learning_starts=1_000, seed=0, compile_update=True, **kwargs)
    model.learn(PENDULUM_STEPS)
    mean_return, _ = evaluate_policy(model, model.get_env(), n_eval_episodes=10)
    print(f"{algo.__name__} {kwargs}: mean return {mean_return:.1f} after {PENDULUM_STEPS} steps")
    # the squashed-Gaussian and deterministic actors must solve it; CNF and VQL must clearly beat random
    assert mean_return > (PENDULUM_THRESHOLD if kwargs["policy"] == "MlpPolicy" else IMPROVED_ON_RANDOM)
