"""The compiled update (``compile_update``): the same numbers as the eager one, chosen by run length, and the
model still saves, loads, changes environment and stops on a non-finite loss with it on."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from envs import NaNRewardAfter
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure

from sb3_stabq import AQL, TD2GN, NonFiniteLossError, SACLite
from sb3_stabq.update.compile import AUTO_COMPILE_MIN_STEPS

SMALL = {"learning_starts": 50, "batch_size": 32, "policy_kwargs": {"net_arch": [32, 32]}, "seed": 0}


def _model(algo: str, compile_update, **overrides):
    env = overrides.pop("env", None) or gym.make("Pendulum-v1")
    kwargs = {**SMALL, "compile_update": compile_update, **overrides}
    if algo == "td2gn":
        return TD2GN("MlpPolicy", env, **kwargs)
    if algo == "aql":
        return AQL("MlpPolicy", env, asymmetry=0.7, **kwargs)
    return SACLite({"saclite": "MlpPolicy", "saclite-cnf": "CNFPolicy", "saclite-vql": "VQLPolicy"}[algo], env, **kwargs)


# the flow and variational actors compile for a minute or more each with an empty Inductor cache: the compile tier
@pytest.mark.parametrize(
    "algo",
    [
        "saclite",
        pytest.param("saclite-cnf", marks=pytest.mark.compile),
        pytest.param("saclite-vql", marks=pytest.mark.compile),
    ],
)
def test_compiled_saclite_update_equals_eager(algo):
    """Same initial networks, same batch, same seeds: the same losses and parameters after each of 3 updates."""
    eager, compiled = (_model(algo, flag, learning_starts=1000) for flag in (False, True))
    for model in (eager, compiled):
        model.learn(100)  # collection only (learning_starts=1000): the two buffers hold the same transitions
    batch = eager.replay_buffer.sample(32)
    for model in (eager, compiled):
        model.replay_buffer.sample = lambda *args, **kwargs: batch
        model.set_logger(configure(None, []))
    for step in range(3):
        logged = []
        for model in (eager, compiled):
            th.manual_seed(100 + step)
            model.train(gradient_steps=1, batch_size=32)
            logged.append(dict(model.logger.name_to_value))
        for key in ("train/critic_loss", "train/actor_loss", "train/ent_coef_loss", "train/ent_coef"):
            assert logged[1][key] == pytest.approx(logged[0][key], rel=1e-4, abs=1e-6), key
        for ours, theirs in zip(compiled.policy.parameters(), eager.policy.parameters(), strict=True):
            assert th.allclose(ours, theirs, atol=1e-5)
        assert th.allclose(compiled.log_ent_coef, eager.log_ent_coef, atol=1e-6)


def test_auto_compiles_long_runs_only():
    model = _model("td2gn", "auto")
    model.learn(100)
    assert not model._use_compiled and model._compiled_step is None
    model._resolve_compile_update(AUTO_COMPILE_MIN_STEPS + model.learning_starts)
    assert model._use_compiled
    model._resolve_compile_update(AUTO_COMPILE_MIN_STEPS - 1)
    assert not model._use_compiled
    assert not _model("td2gn", False)._use_compiled and _model("td2gn", True)._use_compiled


@pytest.mark.parametrize("bad", ["yes", 1, None])
def test_bad_compile_update_is_rejected(bad):
    with pytest.raises(ValueError, match=r"compile_update=.*use 'auto'"):
        _model("td2gn", bad)


def test_cuda_options_fail_clearly_without_cuda():
    if th.cuda.is_available():
        pytest.skip("this machine has CUDA")
    with pytest.raises(ValueError, match=r"'cuda-graphs' .* needs device='cuda'.*use compile_update=True"):
        _model("td2gn", "cuda-graphs")
    with pytest.raises(ValueError, match=r"torch.cuda.is_available\(\) is False"):  # SB3 put device="cuda" on the CPU
        _model("td2gn", "cuda-graphs", device="cuda")


class _CountTrainLogs(BaseCallback):
    def __init__(self):
        super().__init__()
        self.rollouts = 0

    def _on_rollout_end(self) -> None:
        self.rollouts += 1

    def _on_step(self) -> bool:
        return True


@pytest.mark.parametrize("algo", ["td2gn", "saclite"])
def test_compiled_model_saves_loads_and_keeps_training(algo, tmp_path):
    """The loaded model, a second model of the process, compiles a graph of its own. torch.compile keeps graphs and
    guards on the code object it compiles: with one ``_gradient_step`` shared by every model of a process, each new
    model (an Optuna trial, a loaded model) added an entry, and past Dynamo's recompile limit (8; 1 here) the next
    ones trained eagerly, with a warning."""
    from torch._dynamo.utils import counters

    with th._dynamo.config.patch(recompile_limit=1):
        _compiled_model_saves_loads_and_keeps_training(algo, tmp_path, counters["stats"])


def _compiled_model_saves_loads_and_keeps_training(algo, tmp_path, dynamo_stats):
    graphs = dynamo_stats["unique_graphs"]
    model = _model(algo, True)
    callback = _CountTrainLogs()
    model.learn(120, callback=callback)
    assert callback.rollouts == 120 and model._compiled_step is not None
    assert dynamo_stats["unique_graphs"] == graphs + 1
    obs = np.random.default_rng(0).uniform(-1, 1, (8, 3)).astype(np.float32)
    actions, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model")
    loaded = type(model).load(tmp_path / "model", env=gym.make("Pendulum-v1"))
    assert loaded.compile_update is True and loaded._compiled_step is None
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], actions, atol=1e-6)
    loaded.set_env(gym.make("Pendulum-v1"))
    before = [p.clone() for p in loaded.critic.parameters()]
    loaded.learn(60, reset_num_timesteps=False)  # the loaded optimizer state is the one the compiled step updates
    assert dynamo_stats["unique_graphs"] == graphs + 2, "the loaded model trained without a compiled graph"
    assert any(not th.equal(b, p) for b, p in zip(before, loaded.critic.parameters(), strict=True))
    assert all(th.isfinite(p).all() for p in loaded.policy.parameters())
    state = loaded.critic.optimizer.state[next(iter(loaded.critic.parameters()))]
    assert state["step"].item() == loaded._n_updates > model._n_updates


def test_compiled_update_stops_on_a_non_finite_loss_without_applying_it():
    model = _model("td2gn", True, env=NaNRewardAfter(gym.make("Pendulum-v1"), after=60))
    with pytest.raises(NonFiniteLossError, match=r"critic loss is nan at timestep \d+"):
        model.learn(200)
    assert 60 < model.num_timesteps < 200
    assert all(th.isfinite(p).all() for p in model.policy.parameters())
    state = model.critic.optimizer.state[next(iter(model.critic.parameters()))]
    assert th.isfinite(state["exp_avg"]).all() and th.isfinite(state["exp_avg_sq"]).all()


def test_compiled_update_can_skip_non_finite_losses():
    model = _model("aql", True, env=NaNRewardAfter(gym.make("Pendulum-v1"), after=60), on_non_finite="skip")
    model.learn(200)
    assert model.skipped_updates > 0
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


def test_a_failed_compilation_falls_back_to_the_eager_update(monkeypatch):
    """E.g. a compile-cache file left empty by an interrupted compilation: warn, train on eagerly, lose nothing."""
    from torch._dynamo.exc import BackendCompilerFailed

    from sb3_stabq.update import off_policy

    def broken(step, cuda_graphs, cpp_wrapper):
        def run(*args):
            raise BackendCompilerFailed(
                lambda *a: None, ImportError("/tmp/torchinductor_x/ab/c.main.so: file too short"), None
            )

        return run

    monkeypatch.setattr(off_policy, "compile_gradient_step", broken)
    model = _model("td2gn", True)
    with pytest.warns(RuntimeWarning, match=r"(?s)compiling the update failed.*file too short.*delete that cache"):
        model.learn(80)
    assert not model._use_compiled and model._n_updates == 30  # every gradient step of steps 50..80 ran, eagerly
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


def test_compiled_update_leaves_nothing_behind_per_step():
    """Every call of the compiled step once created a new torch config patch, whose ContextVar the thread's context
    kept for good: 0.2-0.6 KB per gradient step, about 0.2 GB over a 1M-step run."""
    import contextvars

    model = _model("td2gn", True)
    model.learn(60)  # compiles, and a first update
    before = len(contextvars.copy_context())
    model.train(gradient_steps=200, batch_size=32)
    assert len(contextvars.copy_context()) - before < 5
