"""Each lever of the update measured on its own: two models in one process, A without the lever and B with it,
their ``train()`` calls interleaved (A B A B ...), so that the machine's slow phases hit both alike.

Levers (HalfCheetah-v4, batch 256, [256, 256], one thread, ``model.train(gradient_steps=50)`` per call):

- ``native-eager``: the native GroupNorm kernel (``sb3_stabq.networks.native``) in the eager update;
- ``native-compiled``: the same kernel inside the compiled update (``native.IN_COMPILED_UPDATE``);
- ``cpp-wrapper``: Inductor's C++ wrapper around the compiled graph's kernels (``compile_gradient_step(cpp_wrapper=)``);
- ``bf16-critic``: a prototype, not in the package: the critic ensemble's matmuls in bfloat16 (AMX here) with float32
  weights, biases and everything else, compiled;
- the collection side: env-steps/s of SB3's loop with no gradient step (``gradient_steps=0``: the policy's action,
  the exploration noise, the buffer write and the MuJoCo step) and the time of one ``replay_buffer.sample(256)``,
  for TD2GN, SB3's TD3 and SBX's TD3;
- and the compile time of the first gradient step with and without the C++ wrapper, in fresh processes with an empty
  and then a warm Inductor cache.

    python benchmarks/measure/update_levers.py --output benchmarks/results/update_levers.md
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch as th
from contenders import machine, write_report
from throughput import ENV_ID, _subprocess, _warm_model

LEVERS = ("native-eager", "native-compiled", "cpp-wrapper", "bf16-critic")


def _bf16_forward(self: Any, x: th.Tensor) -> th.Tensor:
    """``EnsembleLinear.forward`` with its matmul in bfloat16 where ``self.bf16_prototype`` is set."""
    if not getattr(self, "bf16_prototype", False):
        return _fp32_forward(self, x)
    if x.dim() == 2:
        x = x.expand(self.n_members, *x.shape)
    return th.bmm(x.bfloat16(), self.weight.bfloat16()).float() + self.bias


_fp32_forward: Any = None


def _without_native(model: Any) -> None:
    from sb3_stabq.networks.layers import FeatureGroupNorm

    for module in model.policy.modules():
        if isinstance(module, FeatureGroupNorm):
            module.native = False


def measure_pair(lever: str, algo: str, rounds: int, updates: int) -> dict[str, Any]:
    """Median ms per update of A (without the lever) and B (with it), over ``rounds`` interleaved calls."""
    from sb3_stabq.networks import native
    from sb3_stabq.update.compile import compile_gradient_step

    compiled = lever != "native-eager"
    a, b = (_warm_model(algo, ENV_ID, {}, compile_update=compiled) for _ in range(2))
    in_compiled = {id(a): False, id(b): lever == "native-compiled"}
    if lever.startswith("native"):
        _without_native(a)
    if lever == "bf16-critic":
        from sb3_stabq.networks.ensemble import EnsembleLinear

        global _fp32_forward
        _fp32_forward = EnsembleLinear.forward
        EnsembleLinear.forward = _bf16_forward  # type: ignore[method-assign]
        for module in b.critic.modules():
            if isinstance(module, EnsembleLinear):
                module.bf16_prototype = True
    if lever == "cpp-wrapper":
        for model, cpp_wrapper in ((a, False), (b, True)):
            model._compiled_step = compile_gradient_step(model._gradient_step, cuda_graphs=False, cpp_wrapper=cpp_wrapper)
    times: dict[int, list[float]] = {id(a): [], id(b): []}
    for index in range(rounds + 1):  # the first round compiles / warms up and is not counted
        for model in (a, b):
            native.IN_COMPILED_UPDATE = in_compiled[id(model)]
            start = time.perf_counter()
            model.train(gradient_steps=updates, batch_size=256)
            if index:
                times[id(model)].append(1e3 * (time.perf_counter() - start) / updates)
    native.IN_COMPILED_UPDATE = False
    without, with_lever = (statistics.median(times[id(m)]) for m in (a, b))
    return {"without_ms": without, "with_ms": with_lever}


def measure_collection(name: str, steps: int = 3000, samples: int = 500) -> dict[str, float]:
    """Env-steps/s of the loop without training, and ms per ``replay_buffer.sample(256)``, of contender ``name``."""
    from contenders import make_model

    th.set_num_threads(1)
    model = make_model(name, ENV_ID, learning_starts=100, compile_update=False)
    model.gradient_steps = 0  # SB3's loop then never calls train()
    model.learn(300)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    steps_per_second = steps / (time.perf_counter() - start)
    start = time.perf_counter()
    for _ in range(samples):
        model.replay_buffer.sample(256)
    return {"steps_per_second": steps_per_second, "sample_ms": 1e3 * (time.perf_counter() - start) / samples}


def measure_compile(cpp_wrapper: bool) -> dict[str, float]:
    """Seconds of the first compiled gradient step of TD2GN in this process."""
    from sb3_stabq.update.compile import compile_gradient_step

    model = _warm_model("td2gn", ENV_ID, {}, compile_update=True)
    model._compiled_step = compile_gradient_step(model._gradient_step, cuda_graphs=False, cpp_wrapper=cpp_wrapper)
    start = time.perf_counter()
    model.train(gradient_steps=1, batch_size=256)
    return {"seconds": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--updates", type=int, default=50, help="gradient steps per timed train() call")
    parser.add_argument("--algos", nargs="*", default=["td2gn", "aql", "saclite", "saclite-cnf", "saclite-vql"])
    parser.add_argument("--output", type=Path, default=None)
    parser.add_argument("--pair", nargs=2, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--compile", choices=["on", "off"], default=None, help=argparse.SUPPRESS)
    parser.add_argument("--collection", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.pair:
        print(json.dumps(measure_pair(*args.pair, rounds=args.rounds, updates=args.updates)))
        return
    if args.compile:
        print(json.dumps(measure_compile(args.compile == "on")))
        return
    if args.collection:
        print(json.dumps(measure_collection(args.collection)))
        return

    timing = ["--rounds", str(args.rounds), "--updates", str(args.updates)]
    lines = [
        f"# Levers of the update, each on its own ({ENV_ID})",
        "",
        f"Command: `python {' '.join(['benchmarks/measure/update_levers.py', *sys.argv[1:]])}`",
        "",
        f"Machine: {machine()}",
        "",
        f"Two models in one fresh process per row, A without the lever and B with it, {args.rounds} interleaved rounds of"
        f" `train(gradient_steps={args.updates})` after a warm-up round; batch 256, [256, 256], one thread. Medians.",
        "",
        "| lever | algorithm | without (ms / update) | with (ms / update) | with / without |",
        "|---|---|---|---|---|",
    ]
    for lever in LEVERS:
        for algo in args.algos if lever == "cpp-wrapper" else ["td2gn"]:
            out = _subprocess("--pair", lever, algo, *timing, script=__file__)
            ratio = out["with_ms"] / out["without_ms"]
            lines.append(f"| {lever} | {algo} | {out['without_ms']:.2f} | {out['with_ms']:.2f} | {ratio:.3f} |")
            print(lines[-1], file=sys.stderr)
    lines += [
        "",
        "The collection side, each contender in a fresh process: env-steps/s of the training loop without gradient steps"
        " (3000 steps after 300), and one `replay_buffer.sample(256)`.",
        "",
        "| contender | env-steps/s, no training | ms per env-step | sample(256) ms |",
        "|---|---|---|---|",
    ]
    for name in ("td2gn", "sb3-td3", "sbx-td3"):
        out = _subprocess("--collection", name, script=__file__)
        rate = out["steps_per_second"]
        lines.append(f"| {name} | {rate:.0f} | {1e3 / rate:.2f} | {out['sample_ms']:.3f} |")
    lines += [
        "",
        "Compile time of TD2GN's first gradient step (s), each in a fresh process: an empty Inductor cache, then the"
        " cache the first process wrote.",
        "",
        "| C++ wrapper | empty cache | warm cache |",
        "|---|---|---|",
    ]
    for switch in ("off", "on"):
        with tempfile.TemporaryDirectory() as cache:
            cold, warm = (
                _subprocess("--compile", switch, extra_env={"TORCHINDUCTOR_CACHE_DIR": cache}, script=__file__)["seconds"]
                for _ in range(2)
            )
        lines.append(f"| {switch} | {cold:.1f} | {warm:.1f} |")
    write_report(lines, args.output)


if __name__ == "__main__":
    main()
