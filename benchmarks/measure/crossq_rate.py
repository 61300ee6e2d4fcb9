"""Steps per second of CrossQ on HalfCheetah-v4, one thread, each measurement in a fresh process: sb3-contrib's
(PyTorch) at its defaults (critic [1024, 1024]), SBX's (JAX) at its defaults (the same: critic [1024, 1024], lr
1e-3, policy_delay 3, learning_starts 100, batch 256), and optionally sb3-contrib's with the RL Zoo's MuJoCo entry
(critic [2048, 2048]). The rounds interleave the contenders; each times ``--steps`` steps after a warm-up of 150
(learning from step 100, so SBX's compilation is done before the clock starts). Then the critic's three matrix
products (batch 512 = observations and next observations together, 1024 x 1024: forward, weight gradient, input
gradient) in PyTorch and in JAX, one thread, for the FLOP/s behind the rates. zoo_configs/recipe_1e5.yml chose
CrossQ's hyperparameters by these rates (a run must fit in 3 hours here). Run on quiet cores:

    python benchmarks/measure/crossq_rate.py --output benchmarks/results/crossq_rate.md
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from contenders import ONE_THREAD, machine, write_report

CONTENDERS = {
    "sb3-contrib": "sb3-contrib CrossQ, defaults (critic [1024, 1024])",
    "sbx": "SBX CrossQ, defaults (critic [1024, 1024])",
    "sb3-contrib-zoo": "sb3-contrib CrossQ, the RL Zoo's MuJoCo entry (critic [2048, 2048])",
}
WARM_UP = 150


def rate(name: str, steps: int) -> float:
    """Steps per second of contender ``name`` over ``steps`` steps after the warm-up."""
    if name == "sbx":
        from sbx import CrossQ
    else:
        import torch as th
        from sb3_contrib import CrossQ

        th.set_num_threads(1)
    kwargs = {}
    if name == "sb3-contrib-zoo":
        kwargs = {"policy_delay": 3, "policy_kwargs": {"net_arch": {"pi": [256, 256], "qf": [2048, 2048]}}}
    model = CrossQ("MlpPolicy", "HalfCheetah-v4", learning_starts=100, learning_rate=1e-3, seed=0, **kwargs)
    model.learn(WARM_UP)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def matmul_rates(repeats: int = 20) -> dict[str, tuple[float, float]]:
    """GFLOP/s of PyTorch and of JAX (jitted), one thread, for the products of a [1024, 1024] critic layer on a batch
    of 512: forward ``x W^T``, weight gradient ``g^T x``, input gradient ``g W``."""
    import jax
    import jax.numpy as jnp
    import torch as th

    th.set_num_threads(1)
    x, w, g = (th.randn(*shape) for shape in ((512, 1024), (1024, 1024), (512, 1024)))
    products = {
        "forward x W^T": (lambda: th.nn.functional.linear(x, w), jax.jit(lambda a, b: a @ b.T), (x, w)),
        "weight gradient g^T x": (lambda: g.t() @ x, jax.jit(lambda a, b: a.T @ b), (g, x)),
        "input gradient g W": (lambda: g @ w, jax.jit(lambda a, b: a @ b), (g, w)),
    }
    flops = 2 * 512 * 1024 * 1024

    def gflops(run) -> float:
        run()
        start = time.perf_counter()
        for _ in range(repeats):
            run()
        return flops * repeats / (time.perf_counter() - start) / 1e9

    rates = {}
    for name, (torch_product, jax_product, operands) in products.items():
        a, b = (jnp.asarray(t.numpy()) for t in operands)
        rates[name] = (gflops(torch_product), gflops(lambda f=jax_product, a=a, b=b: f(a, b).block_until_ready()))
    return rates


def cpu_model() -> str:
    """The CPU's family, model and vector extensions (two CPUs of one name can differ in them)."""
    fields: dict[str, str] = {}
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    vector = [flag for flag in ("avx2", "fma", "avx512f", "avx512_bf16") if flag in fields.get("flags", "").split()]
    return f"family {fields.get('cpu family')} model {fields.get('model')}, {' '.join(vector)}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contenders", nargs="+", choices=list(CONTENDERS), default=["sb3-contrib", "sbx"])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--output", type=Path)
    parser.add_argument("--child", choices=[*CONTENDERS, "matmul"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child == "matmul":
        print(json.dumps(matmul_rates()))
        return
    if args.child:
        print(json.dumps({"rate": rate(args.child, args.steps)}))
        return
    rates: dict[str, list[float]] = {name: [] for name in args.contenders}
    for _ in range(args.rounds):
        for name in args.contenders:
            done = subprocess.run(
                [sys.executable, __file__, "--child", name, "--steps", str(args.steps)],
                env={**os.environ, **ONE_THREAD},
                capture_output=True,
                text=True,
                check=True,
            )
            rates[name].append(json.loads(done.stdout.splitlines()[-1])["rate"])
            print(f"{name}: {rates[name][-1]:.2f} steps/s", file=sys.stderr)
    base = statistics.median(rates[args.contenders[0]])
    lines = [
        "# CrossQ's steps per second on HalfCheetah-v4",
        "",
        f"Command: `python benchmarks/measure/crossq_rate.py --contenders {' '.join(args.contenders)} --rounds "
        f"{args.rounds} --steps {args.steps}`",
        "",
        f"Machine: {machine()}; CPU {cpu_model()}. One thread per contender, quiet cores, {args.steps} timed steps "
        f"after {WARM_UP} of warm-up, {args.rounds} rounds interleaved.",
        "",
        f"| contender | steps/s, median (rounds) | h per 1e5 steps | against {args.contenders[0]} |",
        "|---|---|---|---|",
    ]
    for name, measured in rates.items():
        median = statistics.median(measured)
        rounds = ", ".join(f"{r:.2f}" for r in measured)
        lines.append(f"| {CONTENDERS[name]} | {median:.2f} ({rounds}) | {1e5 / median / 3600:.1f} | {median / base:.2f}x |")
    done = subprocess.run(
        [sys.executable, __file__, "--child", "matmul"],
        env={**os.environ, **ONE_THREAD},
        capture_output=True,
        text=True,
        check=True,
    )
    lines += [
        "",
        "The critic's matrix products (batch 512, 1024 x 1024), GFLOP/s, one thread:",
        "",
        "| product | PyTorch | JAX |",
        "|---|---|---|",
    ]
    for name, (torch_rate, jax_rate) in json.loads(done.stdout.splitlines()[-1]).items():
        lines.append(f"| {name} | {torch_rate:.1f} | {jax_rate:.1f} |")
    write_report(lines, args.output)


if __name__ == "__main__":
    main()
