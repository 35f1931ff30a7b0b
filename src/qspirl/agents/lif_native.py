"""Native CPU kernels of the Norse LIF layer: ``csrc/lif.c``, compiled on first use and cached
(:mod:`qspirl.agents.native`).

The torch path of :class:`qspirl.agents.spiking._NorseBPTT` is one (T, T) drive-kernel GEMM, then
a loop over T of small whole-batch operations, and back again: at T = 20 most of a spiking layer's
cost is those operations' dispatch and the GEMM's products with the kernel's zeros above its
diagonal. These C kernels run the same operations in the same order, rounded alike, on 64 columns
at a time through all T steps, and skip the ±0 terms (which leave the GEMM's sums unchanged), so
they give the torch path's bits (tests/unit/agents/test_lif_native.py checks it to the bit, on both
builds). Without a compiler, or with ``QSPIRL_LIF_KERNELS=torch``, the torch path runs instead,
with the same numbers, slower.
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
SOURCES: tuple[Path, ...] = (native.SOURCE_DIR / "lif.c", native.SOURCE_DIR / "lif_kernels.h")
#: Set to ``torch`` to run the torch path (``native``, the default, uses these where it can).
SWITCH = "QSPIRL_LIF_KERNELS"
#: Columns a block runs through all T steps (``COLUMNS`` of lif.c): the size of the kernels' scratch.
COLUMNS = 64

_SUFFIX = {torch.float32: "f32", torch.float64: "f64"}


def build(directory: Path | None = None, avx2: bool | None = None) -> Path:
    """The LIF library built (or found) in ``directory`` (default the cache), with AVX2 and FMA where the
    CPU has them (without, its fused multiply-adds are libm's ``fma``: the same bits, slower)."""
    return native.build("lif", SOURCES, directory, avx2, avx2_flags=("-mavx2", "-mfma"))


class Kernels:
    """The compiled library's two entry points, on torch tensors of shape (K, T, M)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        library = ctypes.CDLL(str(path))
        pointer, integer, size = ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t
        self._forward = {dtype: getattr(library, f"qspirl_lif_forward_{suffix}") for dtype, suffix in _SUFFIX.items()}
        self._backward = {dtype: getattr(library, f"qspirl_lif_backward_{suffix}") for dtype, suffix in _SUFFIX.items()}
        for dtype in _SUFFIX:
            self._forward[dtype].argtypes = [pointer] * 6 + [integer, integer, size]
            self._backward[dtype].argtypes = [pointer] * 5 + [integer, pointer, pointer, integer, integer, size]

    @staticmethod
    def takes(current: torch.Tensor) -> bool:
        """Whether a current (K, T, M) can run here: on the CPU, float32 or float64."""
        return current.device.type == "cpu" and current.dtype in _SUFFIX and current.dim() == 3

    def forward(
        self, current: torch.Tensor, kernels: torch.Tensor, leaks: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(membrane u, spikes z) (K, T, M) of the LIF recursion on ``current`` with each run's (T, T)
        drive kernel and leak (K, 1)."""
        current, kernels, leaks = (t.detach().contiguous() for t in (current, kernels, leaks))
        membrane, spikes = torch.empty_like(current), torch.empty_like(current)
        runs, steps, columns = current.shape
        scratch = torch.empty(steps * COLUMNS, dtype=current.dtype)
        self._forward[current.dtype](
            current.data_ptr(), kernels.data_ptr(), leaks.data_ptr(), membrane.data_ptr(), spikes.data_ptr(),
            scratch.data_ptr(), runs, steps, columns,
        )  # fmt: skip
        return membrane, spikes

    def backward(
        self,
        membrane: torch.Tensor,
        spikes: torch.Tensor,
        grad_spikes: torch.Tensor,
        kernels: torch.Tensor,
        leaks: torch.Tensor,
        reset_in_graph: bool,
    ) -> torch.Tensor:
        """∂L/∂current (K, T, M) from ∂L/∂spikes, by the backpropagation through time of :class:`_NorseBPTT`."""
        grad_spikes = grad_spikes.to(membrane.dtype).contiguous()
        kernels, leaks = kernels.contiguous(), leaks.contiguous()
        grad_current = torch.empty_like(membrane)
        runs, steps, columns = membrane.shape
        scratch = torch.empty(steps * COLUMNS, dtype=membrane.dtype)
        self._backward[membrane.dtype](
            membrane.data_ptr(), spikes.data_ptr(), grad_spikes.data_ptr(), kernels.data_ptr(),
            leaks.data_ptr(), int(reset_in_graph), grad_current.data_ptr(), scratch.data_ptr(), runs, steps, columns,
        )  # fmt: skip
        return grad_current


def enabled() -> bool:
    """Whether ``QSPIRL_LIF_KERNELS`` lets the native kernels run (anything but ``torch``)."""
    return native.enabled(SWITCH)


@functools.cache
def load() -> Kernels | None:
    """The kernels of this process, built on first use; None (logged once) where they cannot be built."""
    return native.load(build, Kernels, SWITCH, log, "the LIF layers run on torch")
