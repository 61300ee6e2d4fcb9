"""GroupNorm + ReLU, compiled forward and backward, in two memory layouts of the critic's activations.

The package keeps activations batch-major, ``(members, batch, features)``; Inductor then reduces each group of 16
contiguous features with a horizontal vector reduction. The alternative design keeps them feature-major,
``(members, features, batch)``, so that a group's reduction runs across the batch with vertical vector adds.
Same numbers (checked below); this measures whether the layout pays on this CPU (one thread, (2, 256, 256)). Beside
them, eager: the batch-major ``F.layer_norm`` and the package's native AVX-512 GroupNorm kernel
(``sb3_stabq.networks.native``), the two choices of the eager update; and the forward alone of each.

    python benchmarks/measure/groupnorm_layout.py --output benchmarks/results/groupnorm_layout.md
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch as th
import torch.nn.functional as F
from contenders import machine, write_report

from sb3_stabq.networks import native

MEMBERS, BATCH, WIDTH, GROUPS = 2, 256, 256, 16


def batch_major(h: th.Tensor) -> th.Tensor:
    """The package's layout: ``(members, batch, width)``, ``F.layer_norm`` over each group."""
    grouped = h.unflatten(-1, (GROUPS, WIDTH // GROUPS))
    return F.relu(F.layer_norm(grouped, grouped.shape[-1:], eps=1e-5).flatten(-2))


def feature_major(h: th.Tensor) -> th.Tensor:
    """The alternative: ``(members, width, batch)``, statistics over the group's features (dimension -2)."""
    grouped = h.unflatten(-2, (GROUPS, WIDTH // GROUPS))
    var, mean = th.var_mean(grouped, dim=-2, keepdim=True, correction=0)
    return F.relu(((grouped - mean) * th.rsqrt(var + 1e-5)).flatten(-3, -2))


def native_kernel(h: th.Tensor) -> th.Tensor:
    """The batch-major layout through the native kernel (``FeatureGroupNorm`` in the eager update)."""
    return F.relu(native.group_norm16(h, 1e-5))


def microseconds(function, x: th.Tensor, compiled: bool = True, backward: bool = True, repeats: int = 500) -> float:
    """Forward (+ backward) of ``sum(function(x)^2)``, compiled or eager, per call."""
    loss = th.compile(lambda t: function(t).square().sum()) if compiled else (lambda t: function(t).square().sum())

    def step() -> None:
        if backward:
            x.grad = None
            loss(x).backward()
        else:
            with th.no_grad():
                loss(x)

    for _ in range(20):
        step()
    start = time.perf_counter()
    for _ in range(repeats):
        step()
    return (time.perf_counter() - start) / repeats * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args()
    th.set_num_threads(1)
    x_batch = th.randn(MEMBERS, BATCH, WIDTH, requires_grad=True)
    x_feature = x_batch.detach().transpose(-1, -2).contiguous().requires_grad_(True)
    difference = (batch_major(x_batch) - feature_major(x_feature).transpose(-1, -2)).abs().max().item()
    columns = [(batch_major, x_batch, True), (feature_major, x_feature, True), (batch_major, x_batch, False)]
    if native.available():
        columns.append((native_kernel, x_batch, False))
        difference = max(difference, (batch_major(x_batch) - native_kernel(x_batch)).abs().max().item())
    rows = [
        [microseconds(f, x, compiled, backward) for backward in (True, False) for f, x, compiled in columns]
        for _ in range(args.rounds)
    ]
    names = ["batch-major, compiled", "feature-major, compiled", "batch-major, eager", "native kernel, eager"]
    names = names[: len(columns)]
    header = [f"{name} {part} us" for part in ("forward + backward", "forward") for name in names]
    lines = [
        "# GroupNorm layout: batch-major (the package) against feature-major, and the native kernel",
        "",
        "Command: `python benchmarks/measure/groupnorm_layout.py" + (f" --output {args.output}`" if args.output else "`"),
        "",
        f"Machine: {machine()}; one thread; (2, 256, 256) activations, 16 groups; GroupNorm + ReLU.",
        "",
        f"Largest difference between the outputs: {difference:.1e}."
        + ("" if native.available() else " The native kernel is not available here."),
        "",
        "| round | " + " | ".join(header) + " |",
        "|---|" + "---|" * len(header),
        *[f"| {i + 1} | " + " | ".join(f"{v:.0f}" for v in row) + " |" for i, row in enumerate(rows)],
    ]
    write_report(lines, args.output)


if __name__ == "__main__":
    main()
