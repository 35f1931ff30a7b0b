"""Time the VQC: our batched simulator, on its native kernels and on its torch kernels, against
PennyLane default.qubit, one CPU thread.

Run: .venv/bin/python benchmarks/bench_vqc.py
Prints the median milliseconds of forward+backward for a batch of 128 and of a single-state
forward without gradients, for each, and their ratios to the native kernels. Medians of wall time and of this process's
CPU time are both shown: on a shared machine the CPU time is the steadier of the two.
Numerics: pinned (``import qspirl``, docs/reproducibility.md), one intra-op thread.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable

from qspirl import numerics

numerics.pin()

import torch  # noqa: E402  (after the pins)

from qspirl.agents import vqc_native  # noqa: E402
from qspirl.agents.vqc import expval_z, pennylane_expval_z  # noqa: E402
from qspirl.constants import N_LAYERS, N_QUBITS  # noqa: E402

BATCH = 128
REPEATS = {"native": 30, "torch": 30, "pennylane": 7}
#: Each simulator: its function and the kernels it runs on (``QSPIRL_VQC_KERNELS``).
SIMULATORS = {"native": (expval_z, "native"), "torch": (expval_z, "torch"), "pennylane": (pennylane_expval_z, "torch")}


def median_ms(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median (wall, CPU) time of fn() in milliseconds, after one warm-up call."""
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start_wall)
        cpu.append(time.process_time() - start_cpu)
    return 1000 * statistics.median(wall), 1000 * statistics.median(cpu)


def forward_backward(simulate: Callable, x: torch.Tensor, scaling: torch.Tensor, weights: torch.Tensor) -> None:
    """One training-style pass: outputs, a scalar loss, gradients into x, scaling and weights."""
    scaling.grad = weights.grad = x.grad = None
    simulate(x, scaling, weights).square().sum().backward()


def single_forward(simulate: Callable, x: torch.Tensor, scaling: torch.Tensor, weights: torch.Tensor) -> None:
    """One state, no gradients (Q-table conversion, greedy action)."""
    with torch.no_grad():
        simulate(x[:1], scaling, weights)


def main() -> None:
    """Measure both simulators in the same run and print a small table."""
    numerics.pin_threads()
    generator = torch.Generator().manual_seed(0)
    shape = (N_LAYERS, N_QUBITS, 3)
    scaling = torch.ones(shape, requires_grad=True)
    weights = (torch.rand(shape, generator=generator) * 6.283).requires_grad_()
    x = torch.randn(BATCH, N_QUBITS, generator=generator).requires_grad_()
    results = {}
    for name, (simulate, kernels) in SIMULATORS.items():
        os.environ[vqc_native.SWITCH] = kernels
        results[name] = (
            median_ms(lambda: forward_backward(simulate, x, scaling, weights), REPEATS[name]),
            median_ms(lambda: single_forward(simulate, x, scaling, weights), 5 * REPEATS[name]),
        )
    print(
        f"VQC {N_QUBITS} qubits, {N_LAYERS} layers, torch threads = {torch.get_num_threads()}, median ms (wall / cpu)"
    )
    print(f"{'':10s} {'fwd+bwd, batch ' + str(BATCH):>22s} {'single-state fwd':>22s}")
    for name, (batch_ms, single_ms) in results.items():
        print(f"{name:10s} {batch_ms[0]:10.2f} / {batch_ms[1]:8.2f} {single_ms[0]:10.2f} / {single_ms[1]:8.2f}")
    for name in ("torch", "pennylane"):
        ratios = [results[name][k][m] / results["native"][k][m] for k in (0, 1) for m in (0, 1)]
        print(
            f"{'ratio':10s} {ratios[0]:9.1f}x / {ratios[1]:7.1f}x {ratios[2]:9.1f}x / {ratios[3]:7.1f}x"
            f"  ({name} / native)"
        )


if __name__ == "__main__":
    main()
