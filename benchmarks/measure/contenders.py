"""The contenders of the benchmarks, built with the benchmarks' common settings, and the machine description.

Shared by ``throughput.py`` and ``memory.py``: batch 256, [256, 256] networks, a 1e6 replay buffer, seed 0;
SB3 TD3 with Gaussian exploration noise 0.1 and its defaults otherwise (policy delay 2); our algorithms with
their defaults (AQL with alpha 0.6). DeepMind Control tasks get the flatten-to-float32 wrapper of our zoo YAML.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

OURS = ("td2gn", "aql", "saclite", "saclite-cnf", "saclite-vql")
# Prototypes measured against the defaults, not offered by the package: TD2GN's thesis configuration (an actor without
# GroupNorm), and TD2GN with TD3's delayed actor (the actor and the target EMA every second gradient step), issue 61.
PROTOTYPES = ("td2gn-thesis", "td2gn-delayed")
# A contender "<ours>-eager" is ours with compile_update=False (the path of short runs); "<ours>-bf16" is ours with
# precision="bf16" (the update's matrix products in bfloat16); "<ours>-mkl" is ours with its float32 products through
# torch's own kernels (MKL) instead of oneDNN, as SB3_STABQ_ONEDNN=0 runs it (sb3_stabq/networks/matmul.py).
SB3 = ("sb3-td3", "sb3-sac")
SBX = ("sbx-td3", "sbx-sac")
SACLITE_POLICIES = {"saclite": "MlpPolicy", "saclite-cnf": "CNFPolicy", "saclite-vql": "VQLPolicy"}
# One thread for torch (and for JAX, SBX), as in the throughput measurements of docs/guide/performance.md (one thread each).
ONE_THREAD = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
    "PYTHONWARNINGS": "ignore",
}


def make_env(env_id: str) -> Any:
    """``gym.make(env_id)``; DeepMind Control tasks flattened to float32 as our zoo YAML does."""
    import gymnasium as gym

    import sb3_stabq.envs

    sb3_stabq.envs.register_optional_envs()
    env = gym.make(env_id)
    if env_id.startswith("dm_control/"):
        env = sb3_stabq.envs.FlattenFloat32Observation(env)
    return env


def make_model(
    name: str,
    env_id: str,
    learning_starts: int,
    buffer_size: int = 1_000_000,
    seed: int = 0,
    compile_update: bool | str = "auto",
    policy_kwargs: dict[str, Any] | None = None,
) -> Any:
    """
    The contender ``name`` (one of ``OURS``, ``SB3``, ``SBX``, or ``<ours>[-eager|-bf16][-mkl]``) on a fresh ``env_id``.

    :param compile_update: our algorithms' ``compile_update`` (``-eager`` contenders: ``False``)
    :param policy_kwargs: extra policy arguments of our algorithms (e.g. ``critic_arch="residual"``)
    """
    env = make_env(env_id)
    common = {"batch_size": 256, "learning_starts": learning_starts, "buffer_size": buffer_size, "seed": seed, "verbose": 0}
    arch = {"net_arch": [256, 256]}
    if name.startswith("sbx-"):
        import sbx

        return (sbx.TD3 if name == "sbx-td3" else sbx.SAC)("MlpPolicy", env, policy_kwargs=arch, **common)
    if name.startswith("sb3-"):
        import numpy as np
        import stable_baselines3 as sb3
        from stable_baselines3.common.noise import NormalActionNoise

        if name == "sb3-td3":
            action_dim = env.action_space.shape[0]
            noise = NormalActionNoise(np.zeros(action_dim), 0.1 * np.ones(action_dim))
            return sb3.TD3("MlpPolicy", env, policy_kwargs=arch, action_noise=noise, **common)
        return sb3.SAC("MlpPolicy", env, policy_kwargs=arch, **common)
    from sb3_stabq.networks import matmul

    precision = "fp32"
    if name.endswith("-mkl"):  # SB3_STABQ_ONEDNN=0, read by the layers' constructors (matmul.available)
        name = name.removesuffix("-mkl")
        os.environ["SB3_STABQ_ONEDNN"] = "0"
        matmul.available.cache_clear()
    if name.endswith("-eager"):
        name, compile_update = name.removesuffix("-eager"), False
    if name.endswith("-bf16"):
        name, precision = name.removesuffix("-bf16"), "bf16"
    ours = {**common, "compile_update": compile_update, "policy_kwargs": policy_kwargs, "precision": precision}
    model = _ours(name, env, ours)
    products = {m.onednn for m in model.policy.modules() if hasattr(m, "onednn")}
    if products != {matmul.available()}:
        raise RuntimeError(f"{name}: the layers' products are not the contender's ({products})")
    return model


def _ours(name: str, env: Any, ours: dict[str, Any]) -> Any:
    import sb3_stabq

    if name == "aql":
        return sb3_stabq.AQL("MlpPolicy", env, asymmetry=0.6, **ours)
    if name == "td2gn":
        return sb3_stabq.TD2GN("MlpPolicy", env, **ours)
    if name == "td2gn-thesis":
        return sb3_stabq.TD2GNThesis("MlpPolicy", env, **ours)
    if name == "td2gn-delayed":
        return _delayed_actor_td2gn()("MlpPolicy", env, **ours)
    if name in SACLITE_POLICIES:
        return sb3_stabq.SACLite(SACLITE_POLICIES[name], env, **ours)
    raise ValueError(f"Unknown contender {name!r}: use one of {[*OURS, *SB3, *SBX]}.")


def _delayed_actor_td2gn() -> type:
    """
    A prototype: TD2GN whose actor and target EMA are updated every second gradient step, as TD3's ``policy_delay=2``.
    Two steps taken in turn: the package's own ``_gradient_step``, and its first half (the TD target and the critic
    step). Each is compiled as the package compiles its step.
    """
    import torch as th

    from sb3_stabq import TD2GN
    from sb3_stabq.td2gn.td2gn import clipped_noise_action
    from sb3_stabq.update.compile import compile_gradient_step

    class DelayedActorTD2GN(TD2GN):
        def _critic_only_step(self, data: Any, lr: th.Tensor) -> dict[str, th.Tensor]:
            with th.no_grad():
                next_actions = clipped_noise_action(
                    self.actor(data.next_observations), self.target_policy_noise, self.target_noise_clip
                )
            critic_loss, q_mean = self._critic_step(data, next_actions, lr)
            return {"critic_loss": critic_loss, "q_mean": q_mean}

        def _gradient_step_function(self) -> Any:
            full = super()._gradient_step_function()
            if not hasattr(self, "_critic_only"):
                self._critic_only = compile_gradient_step(self._critic_only_step, False, True)
                self._turn = 0

            def step(data: Any, lr: th.Tensor) -> dict[str, th.Tensor]:
                self._turn += 1
                return full(data, lr) if self._turn % 2 == 0 else self._critic_only(data, lr)

            return step

    return DelayedActorTD2GN


def write_report(lines: list[str], output: Path | None) -> None:
    """Print a benchmark's markdown report and write it to ``output`` (if given)."""
    report = "\n".join(lines) + "\n"
    print(report)
    if output:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(report)


def machine() -> str:
    """CPU model, core count and library versions of this machine, for the reports."""
    import torch

    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = [f"torch {torch.__version__}", f"Python {platform.python_version()}", f"glibc {platform.libc_ver()[1]}"]
    try:
        import jax
        import sbx

        versions += [f"jax {jax.__version__}", f"sbx {sbx.__version__}"]
    except ImportError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores; " + ", ".join(versions)
