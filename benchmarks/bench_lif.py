"""Time the Norse LIF layer's forward pass and backpropagation through time on its native kernels
against its torch path, one CPU thread, at the shapes a training update gives it.

Run: .venv/bin/python benchmarks/bench_lif.py [--steps 5 10 20 30] [--runs 1 5 16] [--repeats 30]
A layer of 64 neurons on a batch of 128 (M = 8,192 columns a run), K runs stacked as in a bundle;
prints the median CPU milliseconds of forward and of backward on each path and their ratio.
Numerics: pinned (``import qspirl``, docs/reproducibility.md), one intra-op thread; malloc keeping freed
memory as in training (``qspirl.allocator``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from qspirl import allocator, numerics

numerics.pin()

import torch  # noqa: E402  (after the pins)

from qspirl.agents import lif_native  # noqa: E402
from qspirl.agents.spiking import norse_backward, norse_constants, norse_forward  # noqa: E402

BATCH, NEURONS = 128, 64


def median_cpu_ms(fn: Callable[[], object], repeats: int) -> float:
    """Median CPU time of fn() in milliseconds, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.process_time()
        fn()
        times.append(time.process_time() - start)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, nargs="+", default=[5, 10, 20, 30])
    parser.add_argument("--runs", type=int, nargs="+", default=[1, 5, 16])
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    torch.set_num_threads(1)
    allocator.keep_freed_memory()
    kernels = lif_native.load()
    if kernels is None:
        raise SystemExit("the native LIF kernels cannot be built here (see the warning above)")
    print(f"LIF layer of {NEURONS} neurons, batch {BATCH}, one thread; median CPU ms")
    print(
        f"{'T':>3} {'K':>3} {'fwd torch':>10} {'fwd native':>11} {'×':>5} {'bwd torch':>10} {'bwd native':>11} {'×':>5}"
    )
    generator = torch.Generator().manual_seed(0)
    for steps in args.steps:
        kernel, leak = norse_constants(0.04, 0.02, steps, torch.float32)
        for runs in args.runs:
            current = torch.randn(runs, steps, BATCH * NEURONS, generator=generator) * 2 + 0.5
            grad = torch.randn(current.shape, generator=generator)
            kernels_k, leaks_k = kernel.expand(runs, steps, steps), leak.view(1, 1).expand(runs, 1)
            saved = norse_forward(current, kernels_k, leaks_k)
            forward = [median_cpu_ms(lambda f=f: f(current, kernels_k, leaks_k), args.repeats)
                       for f in (norse_forward, kernels.forward)]  # fmt: skip
            backward = [median_cpu_ms(lambda f=f: f(*saved, grad, kernels_k, leaks_k, True), args.repeats)
                        for f in (norse_backward, kernels.backward)]  # fmt: skip
            cells = [f"{ms:>10.2f} {native_ms:>11.2f} {ms / native_ms:>5.1f}" for ms, native_ms in (forward, backward)]
            print(f"{steps:>3} {runs:>3} {cells[0]} {cells[1]}", flush=True)


if __name__ == "__main__":
    main()
