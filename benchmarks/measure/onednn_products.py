"""GFLOP/s of the layers' float32 products, one thread: torch's own (MKL) against oneDNN (sb3_stabq/networks/matmul.py).

For each layer shape of the critic ensemble (2 members) and of the actor, batch 256: the forward product and the two
products of its backward (the gradient of the input and of the weight), as ``torch.baddbmm``/``bmm``/``F.linear``
compute them and as the operators of ``sb3_stabq/networks/native/onednn_linear.cpp`` do.

    OMP_NUM_THREADS=1 python benchmarks/measure/onednn_products.py
"""

from __future__ import annotations

import time
from collections.abc import Callable

import torch as th
import torch.nn.functional as F

from sb3_stabq.networks import matmul

BATCH = 256
CRITIC_SHAPES = [(2, 23, 256), (2, 393, 256), (2, 256, 256), (2, 256, 1), (2, 512, 512)]  # (members, in, out)
ACTOR_SHAPES = [(376, 256), (17, 256), (256, 256), (256, 17)]  # (in, out)


def rate(product: Callable[[], object], flops: int, seconds: float = 0.4) -> float:
    """Sustained GFLOP/s of ``product`` (``flops`` each call)."""
    for _ in range(5):
        product()
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        product()
        count += 1
    return count * flops / (time.perf_counter() - start) / 1e9


def critic_rates(members: int, n_in: int, n_out: int) -> dict[str, float]:
    x, weight = th.randn(BATCH, n_in), th.randn(members, n_in, n_out)
    bias, grad = th.randn(members, 1, n_out), th.randn(members, BATCH, n_out)
    shared = x.expand(members, BATCH, n_in)
    ops = th.ops.sb3_stabq
    flops = 2 * members * BATCH * n_in * n_out
    return {
        "forward MKL": rate(lambda: th.baddbmm(bias, shared, weight), flops),
        "forward oneDNN": rate(lambda: ops.onednn_ensemble_linear(x, weight, bias), flops),
        "grad input MKL": rate(lambda: th.bmm(grad, weight.transpose(1, 2)).sum(0), flops),
        "grad input oneDNN": rate(lambda: ops.onednn_ensemble_linear_backward_input(grad, weight, True), flops),
        "grad weight MKL": rate(lambda: th.bmm(shared.transpose(1, 2), grad), flops),
        "grad weight oneDNN": rate(lambda: ops.onednn_ensemble_linear_backward_weight(grad, x), flops),
    }


def actor_rates(n_in: int, n_out: int) -> dict[str, float]:
    x, weight, bias, grad = th.randn(BATCH, n_in), th.randn(n_out, n_in), th.randn(n_out), th.randn(BATCH, n_out)
    flops = 2 * BATCH * n_in * n_out
    return {
        "forward MKL": rate(lambda: F.linear(x, weight, bias), flops),
        "forward oneDNN": rate(lambda: matmul.linear(x, weight, bias), flops),
        "grad input MKL": rate(lambda: grad @ weight, flops),
        "grad input oneDNN": rate(lambda: matmul.linear(grad, weight.t(), None), flops),
        "grad weight MKL": rate(lambda: grad.t() @ x, flops),
        "grad weight oneDNN": rate(lambda: matmul.linear(grad.t(), x.t(), None), flops),
    }


def main() -> None:
    th.set_num_threads(1)
    if not matmul.build_operators():
        raise SystemExit("the oneDNN operators cannot be built here (they need x86-64, oneDNN in torch, a C++ compiler)")
    rows = [(f"critic, {m} x {i} x {o}", critic_rates(m, i, o)) for m, i, o in CRITIC_SHAPES]
    rows += [(f"actor, {i} x {o}", actor_rates(i, o)) for i, o in ACTOR_SHAPES]
    print("| layer (members x in x out) | forward MKL / oneDNN | grad input MKL / oneDNN | grad weight MKL / oneDNN |")
    print("|---|---|---|---|")
    for name, rates in rows:
        cells = [f"{rates[f'{p} MKL']:.0f} / {rates[f'{p} oneDNN']:.0f}" for p in ("forward", "grad input", "grad weight")]
        print(f"| {name} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
