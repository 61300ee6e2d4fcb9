"""Training throughput of TD2GN, AQL and SACLite against SB3 (and SBX when installed), side by side.

Every contender trains HalfCheetah-v4 with batch 256, [256, 256] networks and one torch thread (one JAX
thread for SBX) in a fresh subprocess; the rounds interleave the contenders (A B C ... A B C ...) so that
a slow phase of the machine hits all of them. Reported: env-steps/s after ``learning_starts`` (median over
rounds) and ratios; the fp32 FLOP count of one TD2GN update against a matmul rate measured on this machine;
and a profile of where a TD2GN update spends its time.

    python benchmarks/throughput.py --rounds 3 --steps 3000 --output benchmarks/results/throughput.md
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from contenders import ONE_THREAD, SB3, SBX, machine, make_model

ENV_ID = "HalfCheetah-v4"
OURS = ("td2gn", "aql", "saclite")


def measure(name: str, learning_starts: int, steps: int) -> float:
    """Env-steps/s of ``steps`` training steps after ``learning_starts`` random steps (run in a subprocess)."""
    import torch

    torch.set_num_threads(1)
    model = make_model(name, ENV_ID, learning_starts)
    model.learn(learning_starts + 50)  # warm-up: fill the buffer, first updates (and JIT compilation for SBX)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def run_contender(name: str, learning_starts: int, steps: int) -> float:
    command = [sys.executable, __file__, "--measure", name, "--learning-starts", str(learning_starts), "--steps", str(steps)]
    result = subprocess.run(command, env={**os.environ, **ONE_THREAD}, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"{name} failed:\n{result.stderr[-2000:]}")
    return float(json.loads(result.stdout.strip().splitlines()[-1])["steps_per_second"])


def td2gn_update_flops(obs_dim: int = 17, action_dim: int = 6, batch: int = 256, width: int = 256, n_critics: int = 2) -> dict:
    """
    fp32 FLOPs of the matmuls of one TD2GN gradient step (2 per multiply-add; a backward pass costs twice its
    forward for weights and inputs, once where only one of the two gradients is needed).
    """

    def mlp(dims: list[int]) -> int:  # forward FLOPs of one network
        return sum(2 * batch * a * b for a, b in itertools.pairwise(dims))

    critic = n_critics * mlp([obs_dim + action_dim, width, width, 1])
    actor = mlp([obs_dim, width, width, action_dim])
    parts = {
        "target: actor(s') forward": actor,
        "target: critic_target(s', a') forward": critic,
        "critic: forward + backward (weights and inputs)": critic * 3,
        "actor: actor(s) forward + backward": actor * 3,
        "actor: critic(s, a) forward + backward (inputs only)": critic * 2,
    }
    parts["total"] = sum(parts.values())
    return parts


def matmul_rate(seconds: float = 2.0) -> float:
    """Sustained fp32 FLOP/s of one thread on the update's main shape, a (2, 256, 256) x (2, 256, 256) bmm."""
    import torch

    torch.set_num_threads(1)
    a, b = torch.randn(2, 256, 256), torch.randn(2, 256, 256)
    for _ in range(20):
        torch.bmm(a, b)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        torch.bmm(a, b)
        count += 1
    return count * 2 * 2 * 256**3 / (time.perf_counter() - start)


def warm_td2gn():
    """A TD2GN model on HalfCheetah with a filled buffer and its first updates done (one torch thread)."""
    import torch

    torch.set_num_threads(1)
    model = make_model("td2gn", ENV_ID, 1000)
    model.learn(1100)
    model.train(gradient_steps=20, batch_size=256)
    return model


def timed_updates(model, updates: int) -> float:
    """Gradient steps per second of ``model.train`` (no environment)."""
    start = time.perf_counter()
    model.train(gradient_steps=updates, batch_size=256)
    return updates / (time.perf_counter() - start)


def profile_update(updates: int = 200) -> str:
    """Top operators by self CPU time over ``updates`` TD2GN gradient steps (torch.profiler)."""
    from torch.profiler import ProfilerActivity, profile

    model = warm_td2gn()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        model.train(gradient_steps=updates, batch_size=256)
    return prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=18, max_name_column_width=40)


def update_rate(updates: int = 300) -> float:
    """TD2GN gradient steps per second (train() alone, no environment)."""

    return timed_updates(warm_td2gn(), updates)


def compile_comparison(updates: int = 300) -> tuple[float, float, float]:
    """
    TD2GN updates/s eager and with ``torch.compile`` on the critic, target critic and actor networks (the
    update's tensor work), and the seconds the first compiled updates took. Decides whether compile pays.
    """
    import torch

    model = warm_td2gn()
    eager = timed_updates(model, updates)
    networks = [model.critic.q_net, model.actor.latent, *([model.critic_target.q_net] if model.critic_target else [])]
    for network in networks:
        network.forward = torch.compile(network.forward, dynamic=False)
    start = time.perf_counter()
    model.train(gradient_steps=5, batch_size=256)
    compile_seconds = time.perf_counter() - start
    return eager, timed_updates(model, updates), compile_seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=3000, help="timed env-steps per contender and round")
    parser.add_argument("--learning-starts", type=int, default=1000)
    parser.add_argument("--contenders", nargs="*", default=None)
    parser.add_argument("--output", type=Path, default=None, help="write the markdown report here")
    parser.add_argument("--measure", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps({"steps_per_second": measure(args.measure, args.learning_starts, args.steps)}))
        return

    try:
        import sbx  # noqa: F401

        contenders = [*OURS, *SB3, *SBX]
    except ImportError:
        contenders = [*OURS, *SB3]
        print("sbx-rl is not installed (pip install -e '.[bench]'): SBX is left out", file=sys.stderr)
    contenders = args.contenders or contenders
    results: dict[str, list[float]] = {name: [] for name in contenders}
    for round_index in range(args.rounds):
        for name in contenders:
            results[name].append(run_contender(name, args.learning_starts, args.steps))
            print(
                f"round {round_index + 1}/{args.rounds} {name}: {results[name][-1]:.1f} steps/s", file=sys.stderr, flush=True
            )
    median = {name: statistics.median(values) for name, values in results.items()}

    command = "python " + " ".join(["benchmarks/throughput.py", *sys.argv[1:]])
    lines = [
        "# Training throughput, HalfCheetah-v4",
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {machine()}",
        "",
        f"Batch 256, [256, 256] networks, one thread; {args.steps} timed env-steps after {args.learning_starts} random ones"
        f" (+50 warm-up), {args.rounds} interleaved rounds, each contender in a fresh process. SB3 TD3 with"
        " Gaussian exploration noise 0.1, its defaults otherwise (policy_delay 2); TD2GN/AQL/SACLite with their defaults.",
        "",
        "| contender | steps/s (median) | rounds |",
        "|---|---|---|",
    ]
    lines += [f"| {name} | {median[name]:.1f} | {', '.join(f'{v:.1f}' for v in results[name])} |" for name in contenders]
    lines += ["", "| ratio | measured | target |", "|---|---|---|"]
    targets = [("td2gn", "sb3-td3", 1.3), ("td2gn", "sbx-td3", 1.0), ("saclite", "sb3-sac", 1.3), ("aql", "sb3-td3", None)]
    for ours, theirs, target in targets:
        if ours in median and theirs in median:
            ratio = median[ours] / median[theirs]
            verdict = "" if target is None else (" (met)" if ratio >= target else " (**missed**)")
            lines.append(f"| {ours} / {theirs} | {ratio:.2f} | {'' if target is None else f'>= {target}'}{verdict} |")

    flops = td2gn_update_flops()
    rate = matmul_rate()
    updates_per_second = update_rate()
    bound_ms = 1e3 * flops["total"] / rate
    eager, compiled, compile_seconds = compile_comparison()
    lines += [
        "",
        "## One TD2GN update against the matmul bound",
        "",
        "| part | fp32 MFLOP |",
        "|---|---|",
        *[f"| {part} | {value / 1e6:.1f} |" for part, value in flops.items()],
        "",
        f"Measured matmul rate (one thread, (2,256,256) bmm): {rate / 1e9:.1f} GFLOP/s, so the bound is {bound_ms:.2f} ms"
        f" per update ({1e3 / bound_ms:.0f} updates/s).",
        f"Measured: {updates_per_second:.0f} TD2GN updates/s without the environment ({1e3 / updates_per_second:.2f} ms),"
        f" achieved / bound = {updates_per_second / (1e3 / bound_ms):.2f}.",
        "",
        "## torch.compile",
        "",
        f"TD2GN updates/s without the environment: eager {eager:.0f}, with `torch.compile` on the critic, target critic"
        f" and actor networks {compiled:.0f} (after {compile_seconds:.0f} s of compilation)."
        + (
            " More than 10% faster: worth an opt-in."
            if compiled > 1.1 * eager
            else " Not 10% faster, within the run-to-run spread of the rounds above: not offered as an option."
        ),
        "",
        "## Where a TD2GN update spends its time (torch.profiler, 200 updates)",
        "",
        "```",
        profile_update(),
        "```",
    ]
    report = "\n".join(lines) + "\n"
    print(report)
    if args.output:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(report)


if __name__ == "__main__":
    main()
