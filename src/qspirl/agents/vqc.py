"""The variational quantum circuit (paper §III-B), written three ways that are tested to agree.

Circuit on q qubits with L layers and trainable ``scaling`` and ``weights`` of shape (L, q, 3):
Hadamard on every qubit; for l = 0 … L−2 a ring of CRot gates, qubit i controlling (i+1) mod q
with angles ``scaling[l, i, k] * x_i + weights[l, i, k]`` (k = 0, 1, 2 in PennyLane's
CRot(phi, theta, omega) order), then Hadamard on every qubit; then the CRot ring of layer L−1;
outputs ⟨Z_i⟩ for i = 0 … q−1.

- :func:`pennylane_qnode` is the reference definition (PennyLane ``default.qubit``).
- :func:`expval_z` is a batched PyTorch state-vector simulator used in training. We wrote our own
  because PennyLane is much slower: ``benchmarks/bench_vqc.py`` (one CPU thread, median CPU time)
  measured forward+backward of a batch of 128 at 6.7 ms against 70 ms for PennyLane's broadcasting
  (10×), and a single-state forward at 0.5 ms against 17 ms (34×); training takes one such
  gradient step per environment step, and the Q-table conversion 2560 forwards. On the CPU its
  kernels are C (:mod:`qspirl.agents.vqc_native`), which give the torch kernels' bits two to three times as fast;
  the torch kernels run on other devices, and wherever the C kernels cannot be built.
- :func:`qiskit_circuit` and :func:`z_observables` run the same circuit on Qiskit backends (paper §IV-D).

PennyLane and Qiskit are imported inside the functions that use them: training needs neither.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from ..constants import N_LAYERS, N_QUBITS, VQC_BACKENDS
from ..errors import ConfigError, import_extra
from . import native, vqc_native
from .hparams import SCALING_INITS

if TYPE_CHECKING:
    from qiskit import QuantumCircuit
    from qiskit.circuit import ParameterExpression, ParameterVector
    from qiskit.quantum_info import SparsePauliOp

log = logging.getLogger(__name__)
#: Angles per CRot gate: (phi, theta, omega).
N_ANGLES: int = 3
#: The simulators of :class:`VQC` (the paper's q and L, ``N_QUBITS`` and ``N_LAYERS``, are in qspirl.constants).
BACKENDS: tuple[str, ...] = VQC_BACKENDS


def ring(n_qubits: int) -> list[tuple[int, int]]:
    """The (control, target) wire pairs of one CRot ring, in the order they are applied."""
    return [(i, (i + 1) % n_qubits) for i in range(n_qubits)]


def _check_shapes(x: torch.Tensor, scaling: torch.Tensor, weights: torch.Tensor) -> None:
    """Raise ValueError naming the tensor whose shape does not fit the circuit."""
    if scaling.ndim != 3 or scaling.shape[2] != N_ANGLES or scaling.shape[0] < 1 or scaling.shape[1] < 2:
        raise ValueError(f"scaling must have shape (n_layers >= 1, n_qubits >= 2, 3), got {tuple(scaling.shape)}")
    if weights.shape != scaling.shape:
        raise ValueError(f"weights shape {tuple(weights.shape)} differs from scaling shape {tuple(scaling.shape)}")
    if x.ndim != 2 or x.shape[1] != scaling.shape[1]:
        raise ValueError(f"x must have shape (batch, {scaling.shape[1]}), got {tuple(x.shape)}")


# ----------------------------------------------------------------------------------------------
# 1. PennyLane reference
# ----------------------------------------------------------------------------------------------


def pennylane_qnode(n_qubits: int = N_QUBITS, n_layers: int = N_LAYERS, diff_method: str = "backprop"):
    """The reference QNode ``qnode(x, scaling, weights)`` -> tuple of q ⟨Z_i⟩, broadcast over x's batch."""
    qml = import_extra("pennylane", "reference", "the PennyLane reference circuit")

    device = qml.device("default.qubit", wires=n_qubits)

    def hadamards() -> None:
        for wire in range(n_qubits):
            qml.Hadamard(wires=wire)

    def crot_ring(x, scaling, weights, layer: int) -> None:
        for control, target in ring(n_qubits):
            angles = [scaling[layer, control, k] * x[..., control] + weights[layer, control, k] for k in range(3)]
            qml.CRot(*angles, wires=[control, target])

    @qml.qnode(device, interface="torch", diff_method=diff_method)
    def circuit(x, scaling, weights):
        hadamards()
        for layer in range(n_layers - 1):
            crot_ring(x, scaling, weights, layer)
            hadamards()
        crot_ring(x, scaling, weights, n_layers - 1)
        return [qml.expval(qml.PauliZ(wire)) for wire in range(n_qubits)]

    return circuit


@functools.cache
def _cached_qnode(n_qubits: int, n_layers: int):
    """One QNode per circuit size, so that VQC modules stay picklable and share it."""
    return pennylane_qnode(n_qubits, n_layers)


def pennylane_expval_z(x: torch.Tensor, scaling: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """⟨Z_i⟩ of shape (B, q) from the PennyLane reference, in x's dtype."""
    _check_shapes(x, scaling, weights)
    qnode = _cached_qnode(scaling.shape[1], scaling.shape[0])
    out = torch.stack(list(qnode(x, scaling, weights)), dim=-1)
    return out.reshape(x.shape).to(x.dtype)


# ----------------------------------------------------------------------------------------------
# 2. Batched PyTorch state-vector simulator
# ----------------------------------------------------------------------------------------------


# Layout: the state is a contiguous (2^q, B) complex tensor, wire 0 the most significant bit and the
# batch last, changed in place; a CRot on (c, t) updates the two views "control 1, target 0/1" with
# per-sample 2×2 entries of shape (B,) broadcast along the contiguous batch axis. The Hadamard
# layers are unnormalised, (√2·H)^{⊗q}, their 2^{-q/2} per layer folded into the initial amplitude,
# and applied as two small real GEMMs (see _hadamards_). Gradients use the adjoint method in a
# custom autograd Function: backward walks the gates in reverse, un-applying each gate (they are
# unitary) to recover the state it saw, so only the final state is stored, and turns each gate's
# products into the three angle gradients in closed form. Recording every gate with autograd
# instead was ~2× slower, from keeping and re-reading ~40 copies of the state; a first version
# built on einsum over batched 2×2 matrices (tiny bmm calls) took 35-70 ms at batch 128.
# Precision follows the inputs: float32 tensors (training) run in complex64, float64 (the tests
# against PennyLane, ~1e-14) in complex128. The kernels stream the state through the cache, so
# the time is memory traffic and kernel count: batch-last keeps each gate's inner loop a
# contiguous run of B amplitudes, and with it complex64 halves the time (fwd+bwd at batch 128:
# 10.7 ms in complex128 with the batch first, 5.8 ms in complex64 with the batch last; complex64
# with the batch first was no faster, its inner loops being as short as one amplitude for gates on
# the last wires). Tried and dropped: updating ψ and μ with one set of kernels on a stacked pair,
# and growing layer 0's state one wire at a time (its gates act on product states): neither
# changed the time measurably.


@functools.cache
def _z_signs(n_qubits: int, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """(2^q, q) table of the eigenvalue ±1 of Z_i on each basis state, wire 0 the most significant bit.

    Built outside inference mode even when first asked for inside it: the cached table is also
    used by forward passes that autograd records.
    """
    with torch.inference_mode(False):
        basis = torch.arange(2**n_qubits)
        bits = torch.stack([(basis >> (n_qubits - 1 - i)) & 1 for i in range(n_qubits)], dim=1)
        return (1 - 2 * bits).to(dtype=dtype, device=device)


def rot_trigonometry(phi: torch.Tensor, theta: torch.Tensor, omega: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """(c, s, cos p, sin p, cos m, sin m) with c, s = cos, sin θ/2 and p, m = (φ ± ω)/2: what Rot(φ, θ, ω)
    and its angles' gradients are built from, computed once for both."""
    c, s = torch.cos(theta / 2), torch.sin(theta / 2)
    plus, minus = (phi + omega) / 2, (phi - omega) / 2
    return c, s, torch.cos(plus), torch.sin(plus), torch.cos(minus), torch.sin(minus)


def _rot_parts(trig: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    """Re and im of u00, u01, u10, u11 of Rot = [[c e^{-ip}, −s e^{im}], [s e^{-im}, c e^{ip}]]."""
    c, s, cos_p, sin_p, cos_m, sin_m = trig
    c_cos, c_sin, s_cos, s_sin = c * cos_p, c * sin_p, s * cos_m, s * sin_m  # each product once (negation is exact)
    return c_cos, -c_sin, -s_cos, -s_sin, s_cos, -s_sin, c_cos, c_sin


def rot_matrices(phi: torch.Tensor, theta: torch.Tensor, omega: torch.Tensor) -> torch.Tensor:
    """PennyLane's Rot(phi, theta, omega) = RZ(omega) RY(theta) RZ(phi), shape (2, 2, *phi.shape), complex."""
    return _matrices_of(rot_trigonometry(phi, theta, omega))


def _matrices_of(trig: tuple[torch.Tensor, ...]) -> torch.Tensor:
    """The complex Rot matrices (2, 2, *shape) from their :func:`rot_trigonometry`."""
    parts = _rot_parts(trig)
    u00, u01, u10, u11 = (torch.complex(parts[i], parts[i + 1]) for i in range(0, 8, 2))
    return torch.stack([torch.stack([u00, u01]), torch.stack([u10, u11])])


def _entries_of(trig: tuple[torch.Tensor, ...]) -> torch.Tensor:
    """The Rot matrices of gates (G, B) in the native kernels' real layout (G, 8, B): the numbers of
    ``vqc_native.split_matrices(_matrices_of(trig))``, without the complex tensors in between."""
    return torch.stack(_rot_parts(trig), dim=1)


def _target_halves(state: torch.Tensor, n_qubits: int, control: int, target: int) -> tuple[torch.Tensor, ...]:
    """Views of the control-1 half of a (2^q, B) state with the target wire at 0 and at 1, each (A, M, R, B)."""
    low, high = min(control, target), max(control, target)
    grid = state.view(2**low, 2, 2 ** (high - low - 1), 2, 2 ** (n_qubits - high - 1), state.shape[-1])
    control_axis, target_axis = (1, 3) if control < target else (3, 1)
    active = grid.select(control_axis, 1)
    return active.unbind(target_axis - (target_axis > control_axis))


def _ring_views(state: torch.Tensor, n_qubits: int) -> list[tuple[torch.Tensor, ...]]:
    """:func:`_target_halves` for each CRot of a ring, built once per buffer."""
    return [_target_halves(state, n_qubits, control, target) for control, target in ring(n_qubits)]


def _gate_entries(matrices: torch.Tensor) -> list[tuple[torch.Tensor, ...]]:
    """Per gate g, the entries (u00, u01, u10, u11) of matrices (2, 2, G, B), each of shape (B,)."""
    n_gates = matrices.shape[2]
    flat = matrices.reshape(4 * n_gates, -1).unbind(0)  # one unbind: cheaper than one per gate
    return [flat[gate::n_gates] for gate in range(n_gates)]


def _apply_2x2_(a0: torch.Tensor, a1: torch.Tensor, u00, u01, u10, u11) -> None:
    """In place (a0, a1) <- (u00 a0 + u01 a1, u10 a0 + u11 a1), entries of shape (B,) on the last axis."""
    new0 = torch.addcmul(a0 * u00, a1, u01)
    a1.mul_(u11).addcmul_(a0, u10)
    a0.copy_(new0)


@functools.cache
def _walsh(n_wires: int, dtype: torch.dtype, device: torch.device, scale: float = 1.0) -> torch.Tensor:
    """scale·(√2·H)^{⊗k}, the (2^k, 2^k) matrix of ±scale, wire 0 the most significant bit.

    Built outside inference mode for the reason given at :func:`_z_signs`.
    """
    with torch.inference_mode(False):
        matrix = torch.full((1, 1), scale, dtype=dtype, device=device)
        for _ in range(n_wires):
            matrix = torch.kron(matrix, torch.tensor([[1.0, 1.0], [1.0, -1.0]], dtype=dtype, device=device))
        return matrix


def _hadamards_(state: torch.Tensor, n_qubits: int, scale: float = 1.0) -> None:
    """In place scale·(√2·H) on every wire of a (2^q, B) state, as two real matmuls.

    The state's real view is a (2^k, 2^{q−k}, 2B) array, so (√2·H)^{⊗k} on the first k wires and
    (√2·H)^{⊗(q−k)} on the rest are each one small GEMM: 2–3× faster here than eight butterflies
    of three elementwise kernels each (batch-128 forward + backward 5.7 → 5.1 ms, same process).
    """
    real = torch.view_as_real(state)
    high = n_qubits // 2
    first = _walsh(high, real.dtype, real.device) @ real.view(2**high, -1)
    second = _walsh(n_qubits - high, real.dtype, real.device, scale) @ first.view(2**high, 2 ** (n_qubits - high), -1)
    real.copy_(second.view_as(real))


def _initial_amplitude(n_qubits: int, n_layers: int) -> float:
    """H^{⊗q}|0…0⟩'s amplitude with the later Hadamard layers' normalisation folded in."""
    return 2.0 ** (-n_qubits * n_layers / 2)


def _run_circuit_torch(matrices: torch.Tensor, n_qubits: int, n_layers: int) -> torch.Tensor:
    """Final state (2^q, B) for the CRot matrices (2, 2, L·q, B), gate g = layer·q + control wire, by the
    torch kernels (any device and batch)."""
    batch = matrices.shape[-1]
    amplitude = _initial_amplitude(n_qubits, n_layers)
    state = torch.full((2**n_qubits, batch), amplitude, dtype=matrices.dtype, device=matrices.device)
    entries, gates = _gate_entries(matrices), _ring_views(state, n_qubits)
    for layer in range(n_layers):
        if layer > 0:
            _hadamards_(state, n_qubits)
        for wire, (a0, a1) in enumerate(gates):
            _apply_2x2_(a0, a1, *entries[layer * n_qubits + wire])
    return state


def _gate_products(mu0: torch.Tensor, mu1: torch.Tensor, psi0: torch.Tensor, psi1: torch.Tensor) -> list[torch.Tensor]:
    """Σ μ_i ψ_j over a gate's control-1 half, for ij = 00, 01, 10, 11, each (B,)."""
    return [(mu * psi).sum(dim=(0, 1, 2)) for mu in (mu0, mu1) for psi in (psi0, psi1)]


def _angle_gradients(a: torch.Tensor, b: torch.Tensor, trig: tuple[torch.Tensor, ...]) -> torch.Tensor:
    """∂L/∂(φ, θ, ω) of shape (3, G, B) from a, b = Re, −Im of the gate products P_ij = Σ μ_i ψ_j
    (2, 2, G, B) and the gates' :func:`rot_trigonometry`.

    With g = conj(P) = a + ib the gradient of L with respect to U (∂L/∂Re U + i ∂L/∂Im U) and
    U = [[c e^{-ip}, −s e^{im}], [s e^{-im}, c e^{ip}]] (c, s = cos, sin θ/2; p, m = (φ ± ω)/2):
    ∂L/∂p = c[(b11 − b00) cos p − (a00 + a11) sin p], ∂L/∂m = −s[(b01 + b10) cos m + (a10 − a01) sin m],
    ∂L/∂θ = ½(−s[(a00 + a11) cos p + (b11 − b00) sin p] + c[(a10 − a01) cos m − (b01 + b10) sin m]).
    Written out rather than left to autograd through :func:`rot_matrices`' complex assembly, which
    took ~0.1 ms more of a batch-128 forward + backward (5.48 against 5.36 ms, same process).
    """
    c, s, cos_p, sin_p, cos_m, sin_m = trig
    diag_a, diag_b = a[0, 0] + a[1, 1], b[1, 1] - b[0, 0]
    off_a, off_b = a[1, 0] - a[0, 1], b[0, 1] + b[1, 0]
    d_plus = c * (diag_b * cos_p - diag_a * sin_p)
    d_minus = -s * (off_b * cos_m + off_a * sin_m)
    d_theta = (c * (off_a * cos_m - off_b * sin_m) - s * (diag_a * cos_p + diag_b * sin_p)) / 2
    return torch.stack([(d_plus + d_minus) / 2, d_theta, (d_plus - d_minus) / 2])


class _AdjointCircuit(torch.autograd.Function):
    """Basis-state probabilities (2^q, B) from the CRot angles (3, L·q, B), adjoint-method gradients.

    Backward carries ψ (un-applied gate by gate) and μ = conj(λ), where λ = ∂L/∂ψ* is the usual
    adjoint state: λ <- U^H λ becomes μ <- Uᵀ μ and the gate gradient λ ψ^H becomes conj(μ ψᵀ),
    all plain products (torch's mixed-conjugate kernels are several times slower); the angles'
    gradients follow from those products in closed form (:func:`_angle_gradients`). On the native
    kernels the state stays in their real and imaginary planes from the forward pass to the
    backward one, and μ = 2 conj(ψ) ∂L/∂|ψ|² is formed on them, as the complex product rounds it.
    """

    @staticmethod
    def forward(ctx, angles: torch.Tensor, n_qubits: int, n_layers: int) -> torch.Tensor:
        """Simulate; keep the gates (their trigonometry and matrices) and the final state."""
        trig = rot_trigonometry(*angles)
        kernels = _native(angles, n_qubits)
        ctx.sizes, ctx.kernels = (n_qubits, n_layers), kernels
        if kernels is not None:
            entries = _entries_of(trig)
            planes = kernels.forward(entries, n_qubits, n_layers, _initial_amplitude(n_qubits, n_layers))
            ctx.save_for_backward(entries, planes, *trig)
            return planes[0].square() + planes[1].square()
        matrices = _matrices_of(trig)
        state = _run_circuit_torch(matrices, n_qubits, n_layers)
        ctx.save_for_backward(matrices, state, *trig)
        return state.real.square() + state.imag.square()

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_probs: torch.Tensor):
        """Per gate, last first: ψ <- U^H ψ, record Σ μ_i ψ_j, μ <- Uᵀ μ; Hadamard layers likewise."""
        gates, final, *trig = ctx.saved_tensors
        n_qubits, n_layers = ctx.sizes
        if ctx.kernels is not None:
            mu = final * 2  # (2, 2^q, B): 2 conj(ψ) ∂L/∂|ψ|², the planes of the complex product below
            mu[1].neg_()
            mu.mul_(grad_probs)
            products = ctx.kernels.backward(gates, final.clone(), mu, n_qubits, n_layers)
            a, b = (part.unflatten(1, (2, 2)).permute(1, 2, 0, 3) for part in (products[:, 0::2], -products[:, 1::2]))
        else:
            mu = (2 * final.conj() * grad_probs).contiguous()  # conj(∂L/∂ψ*), as L depends on |ψ|²
            stacked = _gate_products_torch(gates, final, mu, n_qubits, n_layers).permute(1, 2, 0, 3)
            a, b = stacked.real, -stacked.imag
        return _angle_gradients(a, b, tuple(trig)), None, None


def _gate_products_torch(
    matrices: torch.Tensor, final: torch.Tensor, mu: torch.Tensor, n_qubits: int, n_layers: int
) -> torch.Tensor:
    """Each gate's products Σ μ_a ψ_b (L·q, 2, 2, B) by the torch kernels: per gate, last first,
    ψ <- U^H ψ, the products, μ <- Uᵀ μ; Hadamard layers likewise. ``mu`` is changed in place."""
    psi = final.clone()
    adjoints = _gate_entries(matrices.conj().transpose(0, 1).resolve_conj())
    transposes = _gate_entries(matrices.transpose(0, 1))
    psi_gates, mu_gates = _ring_views(psi, n_qubits), _ring_views(mu, n_qubits)
    products: list[list[torch.Tensor]] = [[] for _ in range(n_layers * n_qubits)]
    for layer in reversed(range(n_layers)):
        for wire in reversed(range(n_qubits)):
            gate = layer * n_qubits + wire
            _apply_2x2_(*psi_gates[wire], *adjoints[gate])
            products[gate] = _gate_products(*mu_gates[wire], *psi_gates[wire])
            _apply_2x2_(*mu_gates[wire], *transposes[gate])
        if layer > 0:
            _hadamards_(psi, n_qubits, 2.0**-n_qubits)  # (√2·H)^{-1} = √2·H / 2 on each wire
            _hadamards_(mu, n_qubits)  # (√2·H)ᵀ = √2·H
    return torch.stack([entry for gate in products for entry in gate]).view(matrices.shape[2], 2, 2, -1)


def _native(circuits: torch.Tensor, n_qubits: int) -> vqc_native.Kernels | None:
    """The native kernels (:mod:`qspirl.agents.vqc_native`) where they take these circuits (their angles or
    matrices), else None."""
    if not vqc_native.enabled() or not vqc_native.Kernels.takes(circuits, n_qubits):
        return None
    return _checked_kernels()


@functools.cache
def _checked_kernels() -> vqc_native.Kernels | None:
    """The native kernels once they have reproduced the torch kernels' bits on a random circuit (one
    check per process, a few milliseconds); None, with a warning, if they cannot be built or differ."""
    kernels = vqc_native.load()
    if kernels is None:
        return None
    with torch.inference_mode(False), torch.no_grad():
        generator = torch.Generator().manual_seed(0)
        angles = torch.rand(3, N_LAYERS * N_QUBITS, vqc_native.LANES, generator=generator) * 4 * math.pi
        matrices = rot_matrices(*angles)
        final = _run_circuit_torch(matrices, N_QUBITS, N_LAYERS)
        mu = torch.randn(final.shape, dtype=final.dtype, generator=generator)
        state = kernels.final_state(matrices, N_QUBITS, N_LAYERS, _initial_amplitude(N_QUBITS, N_LAYERS))
        products = kernels.gate_products(matrices, final, mu, N_QUBITS, N_LAYERS)
        expected = _gate_products_torch(matrices, final, mu.clone(), N_QUBITS, N_LAYERS)
        same = torch.equal(state, final) and torch.equal(products, expected)
    if not same:
        native.warn_mismatch(log, "the VQC's native kernels", kernels.path, "its torch kernels")
        return None
    return kernels


#: Each run's batch is padded to a multiple of this many circuits (two AVX-512 vectors of complex64).
BATCH_ALIGN: int = 16


def _real_dtype(*tensors: torch.Tensor) -> torch.dtype:
    """float64 if any input is double, else float32: the simulator's real precision (state complex64/128)."""
    return torch.float64 if any(t.dtype == torch.float64 for t in tensors) else torch.float32


def expval_z(x: torch.Tensor, scaling: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """⟨Z_i⟩ of shape (B, q) for inputs x (B, q), simulated for the whole batch at once, in x's dtype."""
    _check_shapes(x, scaling, weights)
    return expval_z_runs(x[None], scaling[None], weights[None])[0]


def expval_z_runs(x: torch.Tensor, scaling: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """⟨Z_i⟩ (K, N, q) of K circuits with their own ``scaling``, ``weights`` (K, L, q, 3), each on its
    own inputs x (K, N, q): the K·N circuits are one batch of the simulator.

    Each run's numbers are computed alike whatever K (a bundle of runs, :mod:`qspirl.agents.stacked`):
    the simulator's complex kernels run a row's last few elements through a scalar loop whose
    rounding differs from the vectorised one, so each run's batch is padded with zero inputs to a
    multiple of :data:`BATCH_ALIGN` (no row then has such a tail), and the final contraction with
    the Z signs is one matmul per run (``bmm``).
    """
    runs, batch, n_qubits = x.shape
    padded = -(-batch // BATCH_ALIGN) * BATCH_ALIGN
    if padded != batch:
        x = torch.cat([x, x.new_zeros(runs, padded - batch, n_qubits)], dim=1)
    n_layers = scaling.shape[1]
    real = _real_dtype(x, scaling, weights)
    angles = scaling.to(real)[:, None] * x.to(real)[:, :, None, :, None] + weights.to(real)[:, None]  # (K, N, L, q, 3)
    angles = angles.permute(4, 2, 3, 0, 1).reshape(3, n_layers * n_qubits, runs * padded)  # (3, L·q, K·N)
    probs = _AdjointCircuit.apply(angles, n_qubits, n_layers).view(-1, runs, padded).transpose(0, 1)  # (K, 2^q, N)
    signs = _z_signs(n_qubits, real, probs.device).T.expand(runs, -1, -1)  # (K, q, 2^q)
    return torch.bmm(signs, probs).transpose(1, 2)[:, :batch].to(x.dtype)


# ----------------------------------------------------------------------------------------------
# 3. Qiskit circuit (hardware run, paper §IV-D)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class QiskitVQC:
    """The Qiskit circuit and its parameter vectors; angles are expressions ``s*x + w`` in the circuit.

    Logical wire i is Qiskit qubit i, so ⟨Z_i⟩ is measured by ``z_observables(q)[i]``. The circuit
    keeps x, scaling and weights as separate parameters (q + 2·L·q·3 of them), so the bound values
    are the model's own numbers and the angle arithmetic is visible in the circuit.
    """

    circuit: QuantumCircuit
    inputs: ParameterVector  # "x", length q
    scaling: ParameterVector  # "scaling", length L·q·3, C order of (L, q, 3)
    weights: ParameterVector  # "weights", same layout

    def parameter_dict(self, x: np.ndarray, scaling: np.ndarray, weights: np.ndarray) -> dict:
        """{Parameter: float} for one input x (q,) and arrays scaling, weights (L, q, 3)."""
        values = {}
        for vector, array in ((self.inputs, x), (self.scaling, scaling), (self.weights, weights)):
            flat = np.asarray(array, dtype=float).reshape(-1)
            if flat.size != len(vector):
                raise ValueError(f"{vector.name} needs {len(vector)} values, got {flat.size}")
            values.update(zip(vector, flat.tolist(), strict=False))
        return values

    def parameter_values(self, x: np.ndarray, scaling: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """Values in ``circuit.parameters`` order, (n_params,) for x (q,) or (B, n_params) for x (B, q)."""
        x = np.asarray(x, dtype=float)
        rows = [self.parameter_dict(row, scaling, weights) for row in np.atleast_2d(x)]
        table = np.array([[row[p] for p in self.circuit.parameters] for row in rows])
        return table if x.ndim == 2 else table[0]

    def bind(self, x: np.ndarray, scaling: np.ndarray, weights: np.ndarray) -> QuantumCircuit:
        """The circuit with every parameter assigned, for one input x (q,)."""
        return self.circuit.assign_parameters(self.parameter_dict(x, scaling, weights))


def append_crot(
    circuit: QuantumCircuit,
    phi: float | ParameterExpression,
    theta: float | ParameterExpression,
    omega: float | ParameterExpression,
    control: int,
    target: int,
) -> None:
    """PennyLane's CRot: controlled RZ(omega) RY(theta) RZ(phi), exact with no extra phase.

    Qiskit's RZ and RY equal PennyLane's (both in SU(2)), so the controlled product is the
    product of CRZ(phi), CRY(theta), CRZ(omega), applied in that order.
    """
    circuit.crz(phi, control, target)
    circuit.cry(theta, control, target)
    circuit.crz(omega, control, target)


def qiskit_circuit(n_qubits: int = N_QUBITS, n_layers: int = N_LAYERS) -> QiskitVQC:
    """The VQC as a parametrised ``QuantumCircuit`` (no measurements; add them for a sampler)."""
    import_extra("qiskit", "hardware", "the Qiskit circuit")
    from qiskit import QuantumCircuit
    from qiskit.circuit import ParameterVector

    shape = (n_layers, n_qubits, N_ANGLES)
    inputs = ParameterVector("x", n_qubits)
    scaling = ParameterVector("scaling", n_layers * n_qubits * N_ANGLES)
    weights = ParameterVector("weights", n_layers * n_qubits * N_ANGLES)
    circuit = QuantumCircuit(n_qubits, name="qspirl_vqc")

    def crot_ring(layer: int) -> None:
        for control, target in ring(n_qubits):
            angles = []
            for k in range(N_ANGLES):
                flat = int(np.ravel_multi_index((layer, control, k), shape))
                angles.append(scaling[flat] * inputs[control] + weights[flat])
            append_crot(circuit, *angles, control, target)

    circuit.h(range(n_qubits))
    for layer in range(n_layers - 1):
        crot_ring(layer)
        circuit.h(range(n_qubits))
    crot_ring(n_layers - 1)
    return QiskitVQC(circuit, inputs, scaling, weights)


def z_observables(n_qubits: int = N_QUBITS) -> list[SparsePauliOp]:
    """``SparsePauliOp`` Z on logical wire i = Qiskit qubit i (Qiskit labels are little-endian)."""
    import_extra("qiskit", "hardware", "the Qiskit observables")
    from qiskit.quantum_info import SparsePauliOp

    return [SparsePauliOp.from_sparse_list([("Z", [i], 1.0)], num_qubits=n_qubits) for i in range(n_qubits)]


# ----------------------------------------------------------------------------------------------
# The layer
# ----------------------------------------------------------------------------------------------


def _uniform_angles(shape: tuple[int, ...]) -> torch.Tensor:
    """Angles uniform in [0, 2π) from torch's global generator, as TorchLayer's default init draws them."""
    return torch.nn.init.uniform_(torch.empty(shape), b=2 * math.pi)


class VQC(nn.Module):
    """The VQC as a torch layer (q inputs -> q outputs ⟨Z_i⟩ in [-1, 1]) with 2·L·q·3 parameters.

    Initialisation, from torch's global generator (seed it with torch.manual_seed): with
    ``scaling_init="uniform"`` (default) ``scaling`` then ``weights`` uniform in [0, 2π), drawn as
    PennyLane's ``TorchLayer(qnode, {"scaling": …, "weights": …})`` draws them without an
    ``init_method`` (the authors' layer); with ``"ones"``, ``scaling`` = 1 and ``weights`` so drawn.
    """

    def __init__(
        self, n_qubits: int = N_QUBITS, n_layers: int = N_LAYERS, backend: str = "torch", scaling_init: str = "uniform"
    ) -> None:
        super().__init__()
        if backend not in BACKENDS:
            raise ConfigError(f"unknown VQC backend {backend!r}: choose one of {', '.join(BACKENDS)}")
        if n_qubits < 2 or n_layers < 1:
            raise ConfigError(f"VQC needs n_qubits >= 2 and n_layers >= 1, got {n_qubits} and {n_layers}")
        if scaling_init not in SCALING_INITS:
            raise ConfigError(f"unknown VQC scaling_init {scaling_init!r}: choose one of {', '.join(SCALING_INITS)}")
        self.n_qubits, self.n_layers, self.backend = n_qubits, n_layers, backend
        shape = (n_layers, n_qubits, N_ANGLES)
        scaling = _uniform_angles(shape) if scaling_init == "uniform" else torch.ones(shape)
        self.scaling = nn.Parameter(scaling)
        self.weights = nn.Parameter(_uniform_angles(shape))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """⟨Z_i⟩ of shape (B, q) for x of shape (B, q), by the torch simulator or PennyLane."""
        if self.backend == "torch":
            return expval_z(x, self.scaling, self.weights)
        if self.backend == "pennylane":
            return pennylane_expval_z(x, self.scaling, self.weights)
        raise ConfigError(f"unknown VQC backend {self.backend!r}: choose one of {', '.join(BACKENDS)}")

    def extra_repr(self) -> str:
        """Shown by print(module)."""
        return f"n_qubits={self.n_qubits}, n_layers={self.n_layers}, backend={self.backend!r}"
