"""Training throughput of TD2GN, AQL and SACLite against SB3 (and SBX when installed), side by side.

Every contender trains HalfCheetah-v4 with batch 256, [256, 256] networks and one torch thread (one JAX
thread for SBX) in a fresh subprocess; the rounds interleave the contenders (A B C ... A B C ...) so that
a slow phase of the machine hits all of them. Our algorithms run the compiled update (``compile_update=True``,
what ``"auto"`` picks for a run of 50k training steps or more); ``td2gn-eager`` is TD2GN's eager update, what short runs
use. A contender ending in ``-mkl`` multiplies its float32 matrices with torch's own kernels (MKL) instead of
oneDNN, as ``SB3_STABQ_ONEDNN=0`` runs it (``sb3_stabq/networks/matmul.py``). Reported:

- env-steps/s after ``learning_starts`` (median over rounds) and the ratios against the targets;
- compile time of the first process (empty Inductor cache) and of a second one (cached);
- one update (``train`` without the environment) eager and compiled, each through oneDNN and through MKL, and
  compiled under bf16 autocast, against the fp32 matmul FLOP bound at each kernel's measured rate, for HalfCheetah-v4,
  Humanoid-v4 (376-D observations) and the residual critic (``critic_arch="residual"``, 2 blocks of 512/512 and of
  2048/1024);
- a profile of the compiled TD2GN update, kernel by kernel.

    python benchmarks/measure/throughput.py --rounds 3 --steps 2000 --output benchmarks/results/throughput.md
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from contenders import ONE_THREAD, PROTOTYPES, SB3, SBX, machine, make_model, write_report
from onednn_products import rate

ENV_ID = "HalfCheetah-v4"
OURS = ("td2gn", "td2gn-eager", "td2gn-bf16", "aql", "saclite")
# (ours, theirs, target ratio or None)
TARGETS = [
    ("td2gn", "sbx-td3", 1.0),
    ("td2gn", "sb3-td3", 1.3),
    ("saclite", "sbx-sac", 1.0),
    ("aql", "sb3-td3", 1.3),
    ("saclite", "sb3-sac", 1.0),
    ("td2gn-eager", "sb3-td3", None),
    ("td2gn-bf16", "sbx-td3", 1.0),
    ("td2gn-bf16", "td2gn", None),
    ("td2gn", "td2gn-mkl", None),
    ("td2gn-mkl", "sb3-td3", None),
    *((prototype, "sb3-td3", None) for prototype in PROTOTYPES),
]
# Update-only configurations: name -> (env id, policy kwargs, gradient steps per environment step)
RESIDUAL_512 = {"critic_arch": "residual", "n_blocks": 2, "residual_widths": (512, 512)}
UPDATE_CONFIGS: dict[str, tuple[str, dict[str, Any], int]] = {
    "HalfCheetah-v4, [256, 256]": ("HalfCheetah-v4", {}, 1),
    "Humanoid-v4, [256, 256]": ("Humanoid-v4", {}, 1),
    "HalfCheetah-v4, [256, 256], 2 gradient steps per env step": ("HalfCheetah-v4", {}, 2),
    "Humanoid-v4, [256, 256], 2 gradient steps per env step": ("Humanoid-v4", {}, 2),
    "HalfCheetah-v4, residual critic (2 blocks 512/512)": ("HalfCheetah-v4", RESIDUAL_512, 1),
    "Humanoid-v4, residual critic (2 blocks 512/512)": ("Humanoid-v4", RESIDUAL_512, 1),
    "HalfCheetah-v4, residual critic (2 blocks 2048/1024)": ("HalfCheetah-v4", {"critic_arch": "residual", "n_blocks": 2}, 1),
}
SECTIONS = ("steps", "compile", "update", "profile")
UPDATE_MODES = ("eager-mkl", "eager", "compiled-mkl", "compiled", "compiled-bf16")


def _subprocess(*arguments: str, extra_env: dict[str, str] | None = None, script: str = __file__) -> dict[str, Any]:
    """Run ``script`` (this one) with ``arguments`` in a fresh one-thread process; its last stdout line is JSON."""
    env = {**os.environ, **ONE_THREAD, **(extra_env or {})}
    result = subprocess.run([sys.executable, script, *arguments], env=env, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(arguments)} failed:\n{result.stderr[-3000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------------------- in a subprocess
def measure_steps(name: str, learning_starts: int, steps: int) -> dict[str, float]:
    """Env-steps/s of ``steps`` training steps after ``learning_starts`` random steps and a warm-up."""
    import torch

    torch.set_num_threads(1)
    model = make_model(name, ENV_ID, learning_starts, compile_update=True)
    start = time.perf_counter()
    model.learn(learning_starts + 50)  # fill the buffer, first updates (compilation, SBX's JIT)
    warm_up = time.perf_counter() - start
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return {"steps_per_second": steps / (time.perf_counter() - start), "warm_up_seconds": warm_up}


def _warm_model(name: str, env_id: str, policy_kwargs: dict[str, Any], compile_update: bool) -> Any:
    import torch

    torch.set_num_threads(1)
    model = make_model(name, env_id, 300, compile_update=compile_update, policy_kwargs=policy_kwargs)
    model.learn(300)  # collection only
    return model


def measure_compile(name: str) -> dict[str, float]:
    """Seconds of the first gradient step (the compilation) and of a later one, in this process."""
    model = _warm_model(name, ENV_ID, {}, compile_update=True)
    start = time.perf_counter()
    model.train(gradient_steps=1, batch_size=256)
    first = time.perf_counter() - start
    start = time.perf_counter()
    model.train(gradient_steps=1, batch_size=256)
    return {"first_step_seconds": first, "later_step_seconds": time.perf_counter() - start}


def measure_update(config: str, mode: str, updates: int) -> dict[str, float]:
    """
    Milliseconds of the TD2GN gradient steps of one environment step (``train(gradient_steps)`` without the
    environment, as ``learn`` calls it at ``train_freq=1``), their fp32 FLOPs and the matmul rates of MKL and oneDNN.

    :param mode: one of ``UPDATE_MODES``
    """
    env_id, policy_kwargs, gradient_steps = UPDATE_CONFIGS[config]
    name = "td2gn" + ("-bf16" if mode == "compiled-bf16" else "") + ("-mkl" if mode.endswith("-mkl") else "")
    model = _warm_model(name, env_id, policy_kwargs, compile_update=not mode.startswith("eager"))
    for _ in range(3):  # compile / warm up
        model.train(gradient_steps=gradient_steps, batch_size=256)
    blocks = []  # the median of 5 timed blocks: a slow phase of the machine spoils one block, not the row
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(max(1, updates // 5)):
            model.train(gradient_steps=gradient_steps, batch_size=256)
        blocks.append(1e3 * (time.perf_counter() - start) / max(1, updates // 5))
    milliseconds = statistics.median(blocks)
    flops, shape = update_flops(model)
    rates = {backend: matmul_rate(*shape, backend=backend) for backend in ("mkl", "onednn")}
    return {"ms": milliseconds, "flops": gradient_steps * flops, **rates}


def profile_compiled_update(updates: int) -> str:
    """Top operators and Inductor kernels by self CPU time over ``updates`` compiled TD2GN gradient steps."""
    import torch._inductor.config
    from torch.profiler import ProfilerActivity, profile

    torch._inductor.config.cpp.enable_kernel_profile = True  # each generated kernel shows in the profile
    model = _warm_model("td2gn", ENV_ID, {}, compile_update=True)
    model.train(gradient_steps=3, batch_size=256)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        model.train(gradient_steps=updates, batch_size=256)
    return prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=30, max_name_column_width=60)


# ------------------------------------------------------------------------------------------------------ FLOP bound
def update_flops(model: Any, batch: int = 256) -> tuple[int, tuple[int, int, int, int]]:
    """
    fp32 FLOPs of the matmuls of one TD2GN gradient step, counted from the model's layers (2 per multiply-add;
    a backward pass costs twice its forward where weights and inputs need gradients, once where only the
    inputs do), and the (members, batch, in, out) shape of the critic's largest layer.

    Per step: actor(s') and critic_target(s', a') forward; the critic forward and backward; actor(s) forward and
    backward; critic(s, a) forward and backward to the actions only: 4 actor + 6 critic forwards.
    """
    from torch import nn

    from sb3_stabq.networks.ensemble import EnsembleLinear

    critic_layers = [m for m in model.critic.modules() if isinstance(m, EnsembleLinear)]
    critic = sum(2 * batch * m.n_members * m.in_features * m.out_features for m in critic_layers)
    actor = sum(2 * batch * m.in_features * m.out_features for m in model.actor.modules() if isinstance(m, nn.Linear))
    largest = max(critic_layers, key=lambda m: m.in_features * m.out_features)
    return 4 * actor + 6 * critic, (largest.n_members, batch, largest.in_features, largest.out_features)


def matmul_rate(members: int, batch: int, inputs: int, outputs: int, backend: str, seconds: float = 1.0) -> float:
    """
    Sustained fp32 FLOP/s of one thread on a (members, batch, in) x (members, in, out) product: ``torch.bmm`` (MKL)
    for ``backend="mkl"``, one oneDNN product per member (``matmul.ensemble_linear``, the critic's) for ``"onednn"``
    (NaN where the oneDNN operators cannot be built).
    """
    import torch

    from sb3_stabq.networks import matmul

    torch.set_num_threads(1)
    if backend == "onednn" and not matmul.build_operators():
        return float("nan")
    a, b, bias = torch.randn(members, batch, inputs), torch.randn(members, inputs, outputs), torch.zeros(members, 1, outputs)

    def product() -> None:
        torch.bmm(a, b) if backend == "mkl" else matmul.ensemble_linear(a, b, bias)

    return 1e9 * rate(product, 2 * members * batch * inputs * outputs, seconds)


# --------------------------------------------------------------------------------------------------------- report
def steps_section(args: argparse.Namespace) -> list[str]:
    contenders = list(args.contenders or [*OURS, *SB3, *SBX])
    try:
        import sbx  # noqa: F401
    except ImportError:
        contenders = [name for name in contenders if name not in SBX]
        print("sbx-rl is not installed (pip install -e '.[bench]'): SBX is left out", file=sys.stderr)
    results: dict[str, list[float]] = {name: [] for name in contenders}
    warm_up: dict[str, list[float]] = {name: [] for name in contenders}
    for round_index in range(args.rounds):
        for name in contenders:
            timing = ["--learning-starts", str(args.learning_starts), "--steps", str(args.steps)]
            out = _subprocess("--measure-steps", name, *timing)
            results[name].append(out["steps_per_second"])
            warm_up[name].append(out["warm_up_seconds"])
            print(f"round {round_index + 1}/{args.rounds} {name}: {out['steps_per_second']:.1f} steps/s", file=sys.stderr)
    median = {name: statistics.median(values) for name, values in results.items()}
    lines = [
        f"Batch 256, [256, 256] networks, one thread; {args.steps} timed env-steps after {args.learning_starts} random"
        f" ones and 50 warm-up steps (which include the compilation), {args.rounds} interleaved rounds, each contender"
        " in a fresh process. SB3 TD3 with Gaussian exploration noise 0.1, its defaults otherwise (policy_delay 2);"
        " TD2GN/AQL/SACLite with their defaults and `compile_update=True`; `td2gn-eager` with `compile_update=False`.",
        "",
        "| contender | steps/s (median) | rounds | warm-up s (first round, later rounds) |",
        "|---|---|---|---|",
    ]
    for name in contenders:
        rounds = ", ".join(f"{v:.1f}" for v in results[name])
        warm = ", ".join(f"{v:.1f}" for v in warm_up[name])
        lines.append(f"| {name} | {median[name]:.1f} | {rounds} | {warm} |")
    lines += ["", "| ratio | measured (median of rounds) | target |", "|---|---|---|"]
    for ours, theirs, target in TARGETS:
        if ours in median and theirs in median:
            ratio = median[ours] / median[theirs]
            verdict = "" if target is None else f">= {target} " + ("(met)" if ratio >= target else "(**missed**)")
            lines.append(f"| {ours} / {theirs} | {ratio:.2f} | {verdict} |")
    return lines


def compile_section() -> list[str]:
    lines = [
        "Seconds of the first gradient step (Dynamo tracing and Inductor compilation) in a process with an empty"
        " Inductor cache, then in a second process with the cache the first one wrote, and of a later step.",
        "",
        "| algorithm | first process | second process (cached) | a later step |",
        "|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as cache:
        for name in ("td2gn", "aql", "saclite"):
            first, second = (
                _subprocess("--measure-compile", name, extra_env={"TORCHINDUCTOR_CACHE_DIR": cache}) for _ in range(2)
            )
            lines.append(
                f"| {name} | {first['first_step_seconds']:.1f} | {second['first_step_seconds']:.1f} |"
                f" {1e3 * second['later_step_seconds']:.1f} ms |"
            )
    return lines


def update_section(updates: int, repeats: int, configs: list[str] | None) -> list[str]:
    lines = [
        "The TD2GN gradient steps of one environment step (`model.train(gradient_steps=G)`, G = 1 unless the row says"
        " 2, as `learn` calls it with `train_freq=1`; replay sampling included, no environment), one thread, each mode"
        f" in a fresh process, the modes interleaved, {repeats} process(es) each (the median). Float32 products"
        " through oneDNN (the package's default on x86-64) or through MKL"
        " (torch's `F.linear`/`bmm`, `SB3_STABQ_ONEDNN=0`). Bound: the fp32 matmul FLOPs of the step (counted from"
        " the model's layers, see `update_flops`) at the rate each kernel sustains on the critic's largest layer"
        ' shape. bf16: the compiled step with `precision="bf16"` (bfloat16 autocast, which the oneDNN path leaves to'
        " torch).",
        "",
        "| configuration | GFLOP / step | MKL GFLOP/s | oneDNN GFLOP/s | bound ms (oneDNN rate) | eager ms (MKL, oneDNN)"
        " | compiled ms (MKL, oneDNN) | compiled bf16 ms | achieved / bound (compiled, oneDNN) | oneDNN speed-up"
        " (compiled) | compiled speed-up (oneDNN) | bf16 speed-up |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for config, (_, policy_kwargs, gradient_steps) in UPDATE_CONFIGS.items():
        if configs and config not in configs:
            continue
        widest = max(policy_kwargs.get("residual_widths", (2048, 1024))) if policy_kwargs else 256
        n = max(5, updates * 256 // widest // gradient_steps)
        runs = [
            {mode: _subprocess("--measure-update", config, mode, "--updates", str(n)) for mode in UPDATE_MODES}
            for _ in range(repeats)
        ]
        ms = {mode: statistics.median(run[mode]["ms"] for run in runs) for mode in UPDATE_MODES}
        flops = runs[0]["eager"]["flops"]
        mkl, onednn = (statistics.median(run[mode][key] for run in runs for mode in UPDATE_MODES) for key in ("mkl", "onednn"))
        bound = 1e3 * flops / onednn
        lines.append(
            f"| {config} | {flops / 1e9:.2f} | {mkl / 1e9:.0f} | {onednn / 1e9:.0f} | {bound:.2f}"
            f" | {ms['eager-mkl']:.2f}, {ms['eager']:.2f} | {ms['compiled-mkl']:.2f}, {ms['compiled']:.2f}"
            f" | {ms['compiled-bf16']:.2f} | {bound / ms['compiled']:.2f} | {ms['compiled-mkl'] / ms['compiled']:.2f}x"
            f" | {ms['eager'] / ms['compiled']:.2f}x | {ms['compiled'] / ms['compiled-bf16']:.2f}x |"
        )
        print(f"update {config}: {lines[-1]}", file=sys.stderr)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=2000, help="timed env-steps per contender and round")
    parser.add_argument("--learning-starts", type=int, default=1000)
    parser.add_argument("--updates", type=int, default=200, help="timed gradient steps of the update-only table")
    parser.add_argument("--repeats", type=int, default=1, help="processes per mode and row of the update-only table")
    parser.add_argument("--configs", nargs="*", choices=list(UPDATE_CONFIGS), default=None, help="update-only rows")
    parser.add_argument("--contenders", nargs="*", default=None)
    parser.add_argument("--output", type=Path, default=None, help="write the markdown report here")
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="the tables to measure")
    parser.add_argument("--measure-steps", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--measure-compile", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--measure-update", nargs=2, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--profile", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure_steps:
        print(json.dumps(measure_steps(args.measure_steps, args.learning_starts, args.steps)))
        return
    if args.measure_compile:
        print(json.dumps(measure_compile(args.measure_compile)))
        return
    if args.measure_update:
        print(json.dumps(measure_update(*args.measure_update, updates=args.updates)))
        return
    if args.profile:
        print(json.dumps({"table": profile_compiled_update(100)}))
        return

    command = "python " + shlex.join(["benchmarks/measure/throughput.py", *sys.argv[1:]])
    lines = [f"# Training throughput, {ENV_ID}", "", f"Command: `{command}`", "", f"Machine: {machine()}"]
    if "steps" in args.sections:
        lines += ["", "## Steps per second", "", *steps_section(args)]
    if "compile" in args.sections:
        lines += ["", "## Compilation time", "", *compile_section()]
    if "update" in args.sections:
        lines += ["", "## One update against the FLOP bound", "", *update_section(args.updates, args.repeats, args.configs)]
    if "profile" in args.sections:
        title = "Where a compiled TD2GN update spends its time (torch.profiler, 100 updates, Inductor kernels by name)"
        lines += ["", f"## {title}", "", "```", _subprocess("--profile")["table"], "```"]
    write_report(lines, args.output)


if __name__ == "__main__":
    main()
