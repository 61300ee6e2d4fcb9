"""GroupNorm + ReLU, compiled forward and backward, in two memory layouts of the critic's activations.

The package keeps activations batch-major, ``(members, batch, features)``; Inductor then reduces each group of 16
contiguous features with a horizontal vector reduction. The alternative design keeps them feature-major,
``(members, features, batch)``, so that a group's reduction runs across the batch with vertical vector adds.
Same numbers (checked below); this measures whether the layout pays on this CPU (one thread, (2, 256, 256)).

    python benchmarks/groupnorm_layout.py --output benchmarks/results/groupnorm_layout.md
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch as th
import torch.nn.functional as F
from contenders import machine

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


def microseconds(function, x: th.Tensor, repeats: int = 500) -> float:
    """Compiled forward + backward of ``sum(function(x)^2)``, per call."""
    compiled = th.compile(lambda t: function(t).square().sum())

    def step() -> None:
        x.grad = None
        compiled(x).backward()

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
    rows = [(microseconds(batch_major, x_batch), microseconds(feature_major, x_feature)) for _ in range(args.rounds)]
    lines = [
        "# GroupNorm layout: batch-major (the package) against feature-major",
        "",
        "Command: `python benchmarks/groupnorm_layout.py" + (f" --output {args.output}`" if args.output else "`"),
        "",
        f"Machine: {machine()}; one thread; (2, 256, 256) activations, 16 groups; compiled forward + backward.",
        "",
        f"Largest difference between the two layouts' outputs: {difference:.1e}.",
        "",
        "| round | batch-major us | feature-major us |",
        "|---|---|---|",
        *[f"| {i + 1} | {a:.0f} | {b:.0f} |" for i, (a, b) in enumerate(rows)],
    ]
    report = "\n".join(lines) + "\n"
    print(report)
    if args.output:
        args.output.write_text(report)


if __name__ == "__main__":
    main()
