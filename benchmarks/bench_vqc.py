"""Time the VQC: our batched simulator, on its native kernels and on its torch kernels, against
PennyLane default.qubit, one CPU thread.

Run: .venv/bin/python benchmarks/bench_vqc.py
Prints the median milliseconds of forward+backward for a batch of 128 and of a single-state
forward without gradients, for each, and their ratios to the native kernels. Medians of wall time and of this process's
CPU time are both shown: on a shared machine the CPU time is the steadier of the two. Then the native
kernels alone on a bundle's batch of 640 circuits: their floating-point rate (the operations their
C source performs, counted by :func:`kernel_flops`) against the core's AVX2 peak.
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
from qspirl.agents.stacked import CIRCUIT_BATCH  # noqa: E402
from qspirl.agents.vqc import _initial_amplitude, expval_z, pennylane_expval_z, rot_matrices  # noqa: E402
from qspirl.constants import N_LAYERS, N_QUBITS  # noqa: E402
from qspirl.numerics import core_ghz, cpu_model  # noqa: E402

BATCH = 128
REPEATS = {"native": 30, "torch": 30, "pennylane": 7}
#: Each simulator: its function and the kernels it runs on (``QSPIRL_VQC_KERNELS``).
SIMULATORS = {"native": (expval_z, "native"), "torch": (expval_z, "torch"), "pennylane": (pennylane_expval_z, "torch")}


#: Single-precision operations a cycle of an AVX2 core with two 256-bit FMA (or one multiply and one
#: add) pipes per kind: 2 × 8 lanes × 2. The kernels are built without FMA contraction, so their
#: multiplies and adds are separate instructions, which AMD's Zen cores issue on separate pipes.
PEAK_FLOP_PER_CYCLE = 32


def walsh_stage_flops(rows: int) -> int:
    """One Walsh stage of ``rows`` rows on one lane (``walsh_rows``): a scaling product per row, one
    addition from zero, then each level h doubles the outputs with two chains of h additions each."""
    additions, h = 1, 1
    while h < rows:
        additions, h = additions + 2 * h * h, 2 * h
    return rows + additions


def products_flops(pairs: int) -> int:
    """A gate's Σ μ_a ψ_b on one lane (``products``): 8 accumulations of a complex product's part (two
    products and two additions) per row pair, then the cascade's carries (8 additions each) and the
    levels added last."""
    carries, i = 0, 0
    for _ in range(pairs):
        i += 1
        if i % 16 == 0:
            for level in range(1, 4):
                carries += 1
                if i & (15 << (4 * level)):
                    break
    return 32 * pairs + 8 * carries + 8 * 3


def kernel_flops(n_qubits: int, n_layers: int) -> tuple[int, int]:
    """Floating-point operations of one circuit (one lane) in the native kernels' forward and backward
    pass, as csrc/vqc_kernels.h performs them: a CRot gate (``gate``) is 2^(q−2) row pairs of 32 (four
    sign products, four outputs of four products and three additions); the Hadamards (``hadamards``)
    are 2 · (2^low + 2^high) Walsh stages; the forward pass runs L·q gates and L − 1 Hadamard layers,
    the backward one per gate U^H on ψ, the products and Uᵀ on μ, and per layer after the first the
    Hadamards on ψ and on μ."""
    pairs = 2 ** (n_qubits - 2)
    gate = 32 * pairs
    high, low = n_qubits // 2, n_qubits - n_qubits // 2
    hadamards = 2 * (2**low * walsh_stage_flops(2**high) + 2**high * walsh_stage_flops(2**low))
    gates = n_layers * n_qubits
    forward = gates * gate + (n_layers - 1) * hadamards
    backward = gates * (2 * gate + products_flops(pairs)) + (n_layers - 1) * 2 * hadamards
    return forward, backward


def kernel_rate(batch: int = CIRCUIT_BATCH, repeats: int = 30) -> None:
    """Print the native kernels' CPU time and floating-point rate on ``batch`` circuits, float32."""
    kernels = vqc_native.load()
    if kernels is None:
        print("native kernels: not built (no C compiler), no rate")
        return
    generator = torch.Generator().manual_seed(1)
    angles = torch.rand((3, N_LAYERS * N_QUBITS, batch), generator=generator) * 6.283
    entries = vqc_native.split_matrices(rot_matrices(*angles))
    amplitude = _initial_amplitude(N_QUBITS, N_LAYERS)
    final = kernels.forward(entries, N_QUBITS, N_LAYERS, amplitude)
    mu = final * torch.rand(final.shape, generator=generator)
    forward_ms = median_ms(lambda: kernels.forward(entries, N_QUBITS, N_LAYERS, amplitude), repeats)[1]
    backward_ms = median_ms(lambda: kernels.backward(entries, final.clone(), mu.clone(), N_QUBITS, N_LAYERS), repeats)[
        1
    ]
    clone_ms = median_ms(lambda: (final.clone(), mu.clone()), repeats)[1]
    backward_ms -= clone_ms
    forward_flops, backward_flops = kernel_flops(N_QUBITS, N_LAYERS)
    ghz = core_ghz()
    peak = PEAK_FLOP_PER_CYCLE * ghz if ghz else None
    print(
        f"native kernels alone, batch {batch}, float32, CPU ms ({cpu_model()}"
        + (f", {ghz:.2f} GHz, AVX2 peak {peak:.0f} GFLOP/s" if peak else "")
        + ")"
    )
    for name, ms, flops in (("forward", forward_ms, forward_flops), ("backward", backward_ms, backward_flops)):
        rate = flops * batch / (ms * 1e6)
        share = f" = {100 * rate / peak:.0f}% of peak" if peak else ""
        print(f"{name:10s} {ms:8.2f} ms  {flops / 1e3:6.1f} kFLOP a circuit  {rate:6.1f} GFLOP/s{share}")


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
    os.environ[vqc_native.SWITCH] = "native"
    kernel_rate()


if __name__ == "__main__":
    main()
