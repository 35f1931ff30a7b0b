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
_DTYPES = (torch.float32, torch.float64, torch.complex64, torch.complex128)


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
    def takes(circuits: torch.Tensor, n_qubits: int) -> bool:
        """Whether the circuits given by ``circuits``, their angles (3, G, B) or CRot matrices (2, 2, G, B), can run
        here: on the CPU, in float32 or 64 (complex64 or 128), 2–10 qubits, B a multiple of :data:`LANES`."""
        return (
            circuits.device.type == "cpu"
            and circuits.dtype in _DTYPES
            and n_qubits in QUBITS
            and circuits.shape[-1] % LANES == 0
        )

    def forward(self, entries: torch.Tensor, n_qubits: int, n_layers: int, amplitude: float) -> torch.Tensor:
        """The final state's real and imaginary planes (2, 2^q, B) of the circuits whose CRot matrices are
        ``entries`` (L·q, 8, B) in :func:`split_matrices`' layout."""
        entries, batch = entries.contiguous(), entries.shape[-1]
        planes = torch.empty((2, 2**n_qubits, batch), dtype=entries.dtype)
        self._forward[entries.dtype](
            entries.data_ptr(), planes[0].data_ptr(), planes[1].data_ptr(), n_qubits, n_layers, batch, amplitude
        )
        return planes

    def backward(
        self, entries: torch.Tensor, psi: torch.Tensor, mu: torch.Tensor, n_qubits: int, n_layers: int
    ) -> torch.Tensor:
        """Each gate's Σ μ_a ψ_b over its control-1 half (L·q, 8, B), the re, im of ab = 00, 01, 10, 11, from the
        planes (2, 2^q, B) of the final state ψ and of μ = conj(∂L/∂ψ*), both overwritten: the adjoint pass of
        :class:`qspirl.agents.vqc._AdjointCircuit`."""
        entries, psi, mu = entries.contiguous(), psi.contiguous(), mu.contiguous()
        products = torch.empty((entries.shape[0], 8, entries.shape[-1]), dtype=entries.dtype)
        pointers = [t.data_ptr() for t in (entries, psi[0], psi[1], mu[0], mu[1], products)]
        self._backward[entries.dtype](*pointers, n_qubits, n_layers, entries.shape[-1])
        return products

    def final_state(self, matrices: torch.Tensor, n_qubits: int, n_layers: int, amplitude: float) -> torch.Tensor:
        """:meth:`forward` on complex CRot matrices (2, 2, L·q, B): the final state (2^q, B), complex."""
        planes = self.forward(split_matrices(matrices), n_qubits, n_layers, amplitude)
        return torch.complex(planes[0], planes[1])

    def gate_products(
        self, matrices: torch.Tensor, final: torch.Tensor, mu: torch.Tensor, n_qubits: int, n_layers: int
    ) -> torch.Tensor:
        """:meth:`backward` on complex CRot matrices (2, 2, L·q, B) and complex states (2^q, B), left unchanged:
        the products (L·q, 2, 2, B), complex."""
        products = self.backward(split_matrices(matrices), _planes(final), _planes(mu), n_qubits, n_layers)
        return torch.complex(products[:, 0::2], products[:, 1::2]).view(matrices.shape[2], 2, 2, -1)


def _planes(state: torch.Tensor) -> torch.Tensor:
    """A complex (2^q, B) state as contiguous real and imaginary planes (2, 2^q, B), a copy."""
    return torch.view_as_real(state).movedim(-1, 0).contiguous()


def split_matrices(matrices: torch.Tensor) -> torch.Tensor:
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
