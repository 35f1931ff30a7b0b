"""Native CPU kernels of the VQC simulator: ``csrc/vqc.c``, compiled on first use and cached
(:mod:`qspirl.agents.native`).

The torch kernels of :mod:`qspirl.agents.vqc` stream the state through memory once per gate, and the
circuit is most of a quantum agent's training time. These C kernels run the same operations in the
same order, rounded alike, on a chunk of circuits at a time while it stays in the cache, so they
give the torch kernels' bits (tests/unit/agents/test_vqc_native.py checks it to the bit, on both
builds) at two to three times their speed (benchmarks/README.md). Without a compiler, or with
``QSPIRL_VQC_KERNELS=torch``, the torch kernels run instead, with the same numbers, slower.
"""

from __future__ import annotations

import ctypes
import functools
import logging
from pathlib import Path

import torch

from . import native

log = logging.getLogger(__name__)

#: The C sources, shipped with the package.
SOURCES: tuple[Path, ...] = (native.SOURCE_DIR / "vqc.c", native.SOURCE_DIR / "vqc_kernels.h")
#: Set to ``torch`` to run the torch kernels (``native``, the default, uses these where it can).
SWITCH = "QSPIRL_VQC_KERNELS"
#: The qubit counts the kernels take (a Walsh stage holds at most 32 rows: q // 2 and q - q // 2 ≤ 5).
QUBITS = range(2, 11)
#: Lanes the kernels process together at the least: a batch is a multiple of it.
LANES = 16

_SUFFIX = {torch.float32: "f32", torch.float64: "f64"}
_C_REAL = {torch.float32: ctypes.c_float, torch.float64: ctypes.c_double}


def build(directory: Path | None = None, avx2: bool | None = None) -> Path:
    """The VQC library built (or found) in ``directory`` (default the cache), AVX2 where the CPU has it."""
    return native.build("vqc", SOURCES, directory, avx2)


class Kernels:
    """The compiled library's two entry points, on torch tensors."""

    def __init__(self, path: Path) -> None:
        self.path = path
        library = ctypes.CDLL(str(path))
        pointer, integer = ctypes.c_void_p, ctypes.c_int
        self._forward = {dtype: getattr(library, f"qspirl_forward_{suffix}") for dtype, suffix in _SUFFIX.items()}
        self._backward = {dtype: getattr(library, f"qspirl_backward_{suffix}") for dtype, suffix in _SUFFIX.items()}
        for dtype in _SUFFIX:
            self._forward[dtype].argtypes = [pointer] * 3 + [integer, integer, ctypes.c_long, _C_REAL[dtype]]
            self._backward[dtype].argtypes = [pointer] * 6 + [integer, integer, ctypes.c_long]

    @staticmethod
    def takes(matrices: torch.Tensor, n_qubits: int) -> bool:
        """Whether these CRot matrices (2, 2, G, B) can run here: on the CPU, complex64 or 128, 2–10 qubits,
        B a multiple of :data:`LANES`."""
        return (
            matrices.device.type == "cpu"
            and matrices.dtype in (torch.complex64, torch.complex128)
            and n_qubits in QUBITS
            and matrices.shape[-1] % LANES == 0
        )

    def final_state(self, matrices: torch.Tensor, n_qubits: int, n_layers: int, amplitude: float) -> torch.Tensor:
        """The final state (2^q, B), complex, of the circuits with CRot matrices (2, 2, L·q, B)."""
        entries = _split_matrices(matrices)
        batch = matrices.shape[-1]
        planes = torch.empty((2, 2**n_qubits, batch), dtype=entries.dtype)
        self._forward[entries.dtype](
            entries.data_ptr(), planes[0].data_ptr(), planes[1].data_ptr(), n_qubits, n_layers, batch, amplitude
        )
        return torch.complex(planes[0], planes[1])

    def gate_products(
        self, matrices: torch.Tensor, final: torch.Tensor, mu: torch.Tensor, n_qubits: int, n_layers: int
    ) -> torch.Tensor:
        """Each gate's Σ μ_a ψ_b over its control-1 half (L·q, 2, 2, B), complex, from the final state ψ and
        μ = conj(∂L/∂ψ*) (both (2^q, B)): the adjoint pass of :class:`qspirl.agents.vqc._AdjointCircuit`."""
        entries = _split_matrices(matrices)
        batch, n_gates = matrices.shape[-1], matrices.shape[2]
        psi, adjoint = _planes(final), _planes(mu)
        products = torch.empty((n_gates, 8, batch), dtype=entries.dtype)
        pointers = [t.data_ptr() for t in (entries, psi[0], psi[1], adjoint[0], adjoint[1], products)]
        self._backward[entries.dtype](*pointers, n_qubits, n_layers, batch)
        return torch.complex(products[:, 0::2], products[:, 1::2]).view(n_gates, 2, 2, batch)


def _planes(state: torch.Tensor) -> torch.Tensor:
    """A complex (2^q, B) state as contiguous real and imaginary planes (2, 2^q, B)."""
    return torch.view_as_real(state).movedim(-1, 0).contiguous()


def _split_matrices(matrices: torch.Tensor) -> torch.Tensor:
    """CRot matrices (2, 2, G, B) complex as the kernels' (G, 8, B) real: u00, u01, u10, u11, each re, im."""
    real = torch.view_as_real(matrices.resolve_conj())
    return real.permute(2, 0, 1, 4, 3).reshape(matrices.shape[2], 8, -1).contiguous()


def enabled() -> bool:
    """Whether ``QSPIRL_VQC_KERNELS`` lets the native kernels run (anything but ``torch``)."""
    return native.enabled(SWITCH)


@functools.cache
def load() -> Kernels | None:
    """The kernels of this process, built on first use; None (logged once) where they cannot be built."""
    return native.load(build, Kernels, SWITCH, log, "the VQC runs on its torch kernels")
