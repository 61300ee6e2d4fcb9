"""TD2GN eager / compiled / CUDA-graph-captured against SB3 TD3 and SAC on one GPU, in one run (steps/s).

Run through ``benchmarks/measure/gpu_check.sh`` on a machine with an NVIDIA GPU (it installs what is missing from
``.whl/``). Each contender trains in a fresh process: ``learning_starts`` random steps, 50 warm-up steps (the
compilation), then ``--steps`` timed steps. Before the timings, a check that the compiled and the captured
update compute what the eager one computes on a fixed batch (largest parameter difference after 3 updates).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from typing import Any

from contenders import machine, make_model

# (label, contender, compile_update)
RUNS: list[tuple[str, str, Any]] = [
    ("sb3-td3", "sb3-td3", "auto"),
    ("sb3-sac", "sb3-sac", "auto"),
    ("td2gn eager", "td2gn", False),
    ("td2gn compiled", "td2gn", True),
    ("td2gn compiled + CUDA graphs", "td2gn", "cuda-graphs"),
]


def env_id() -> str:
    """HalfCheetah-v4 when MuJoCo is installed (the CPU benchmark's environment), else Pendulum-v1."""
    try:
        import mujoco  # noqa: F401

        return "HalfCheetah-v4"
    except ImportError:
        return "Pendulum-v1"


def measure(contender: str, compile_update: Any, learning_starts: int, steps: int) -> dict[str, float]:
    model = make_model(contender, env_id(), learning_starts, compile_update=compile_update)
    assert model.device.type == "cuda", f"{contender} is on {model.device}"
    start = time.perf_counter()
    model.learn(learning_starts + 50)
    warm_up = time.perf_counter() - start
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return {"steps_per_second": steps / (time.perf_counter() - start), "warm_up_seconds": warm_up}


def equality() -> dict[str, float]:
    """Largest |parameter difference| of the compiled and captured TD2GN against eager after 3 fixed updates."""
    import torch as th

    models = {mode: make_model("td2gn", env_id(), 1000, compile_update=mode) for mode in (False, True, "cuda-graphs")}
    for model in models.values():
        model.learn(300)  # collection only: the same transitions in every buffer (same seed)
    batch = models[False].replay_buffer.sample(256)
    for model in models.values():
        model.replay_buffer.sample = lambda *args, **kwargs: batch
    for step in range(3):
        for model in models.values():
            th.manual_seed(100 + step)
            model.train(gradient_steps=1, batch_size=256)
    eager = list(models[False].policy.parameters())
    return {
        str(mode): max((p - q).abs().max().item() for p, q in zip(models[mode].policy.parameters(), eager, strict=True))
        for mode in (True, "cuda-graphs")
    }


def _child(*arguments: str) -> dict[str, Any]:
    result = subprocess.run([sys.executable, __file__, *arguments], capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(arguments)} failed:\n{result.stderr[-3000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--learning-starts", type=int, default=1000)
    parser.add_argument("--child", nargs=2, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--equality", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.equality:
        print(json.dumps(equality()))
        return
    if args.child:
        contender, compile_update = args.child
        value = json.loads(compile_update)
        print(json.dumps(measure(contender, value, args.learning_starts, args.steps)))
        return

    import torch as th

    if not th.cuda.is_available():
        sys.exit(f"No CUDA device here (torch {th.__version__}, torch.cuda.is_available() is False): run this on a GPU.")
    print(f"# GPU check: {th.cuda.get_device_name()}, {env_id()}\n\nMachine: {machine()}; CUDA {th.version.cuda}\n")
    print(f"Command: `bash benchmarks/measure/gpu_check.sh --steps {args.steps}` ({time.strftime('%Y-%m-%d %H:%M')})\n")
    differences = _child("--equality")
    print(
        "Largest parameter difference to the eager update after 3 updates on a fixed batch: "
        + ", ".join(f"compile_update={mode}: {value:.2e}" for mode, value in differences.items())
        + "\n"
    )
    print("| contender | steps/s | warm-up s (incl. compilation) |\n|---|---|---|")
    rates = {}
    for label, contender, compile_update in RUNS:
        timing = ["--learning-starts", str(args.learning_starts), "--steps", str(args.steps)]
        out = _child("--child", contender, json.dumps(compile_update), *timing)
        rates[label] = out["steps_per_second"]
        print(f"| {label} | {out['steps_per_second']:.1f} | {out['warm_up_seconds']:.1f} |", flush=True)
    print("\n| ratio | value |\n|---|---|")
    for label in ("td2gn eager", "td2gn compiled", "td2gn compiled + CUDA graphs"):
        print(f"| {label} / sb3-td3 | {rates[label] / rates['sb3-td3']:.2f} |")
    print(f"| td2gn compiled + CUDA graphs / sb3-sac | {rates['td2gn compiled + CUDA graphs'] / rates['sb3-sac']:.2f} |")


if __name__ == "__main__":
    main()
