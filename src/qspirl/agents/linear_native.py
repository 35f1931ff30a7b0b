"""Native CPU kernels of the stacked Linear layers' products: ``csrc/linear.c``, compiled on first use
and cached (:mod:`qspirl.agents.native`).

Under the numeric pins a stacked Linear's forward ``baddbmm`` and its two gradient ``bmm`` run on
MKL's reproducible SSE2 branch (``MKL_CBWR=COMPATIBLE``), at a third of the speed its AVX2 branch
reaches on these small matrices, and they were half of an SNN bundle's training time. These kernels sum
every output in the order that branch sums it for the shapes the networks use (term by term, in
blocks of 112 for the weight gradient's long sums, the tail columns as four-lane dot products;
linear.c says which), so they give its bits, on AVX2 vectors. The order was read off MKL's results,
not its code, so each (operation, shape) is checked against torch to the bit on random inputs the
first time a process meets it, and the shapes that differ keep torch (tests/unit/agents/
test_linear_native.py checks the shapes of every agent). ``QSPIRL_LINEAR_KERNELS=torch`` turns them off.
"""

from __future__ import annotations

import ctypes
import functools
import logging
from pathlib import Path

import torch

from . import native

log = logging.getLogger(__name__)

#: The C source, shipped with the package.
SOURCES: tuple[Path, ...] = (native.SOURCE_DIR / "linear.c",)
#: Set to ``torch`` to run torch's products (``native``, the default, uses these where they agree).
SWITCH = "QSPIRL_LINEAR_KERNELS"
#: The operations, by the names :func:`agrees` keys its checks with.
OPERATIONS = ("forward", "input_grad", "weight_grad")
#: Rows come in multiples of this (128·T do; a greedy action's 1 or T rows do not): MKL sums the last
#: N mod 8 rows of a forward product in another order, and the forward kernel takes blocks of four rows.
ROW_MULTIPLE = 8
#: Stacks of fewer rows than this, summed over the runs, keep torch: there the kernels save less than
#: their autograd Function and checks cost (a single MLP or QMLP run's 128-row batch: 0.95× side by side;
#: five runs' 640 rows break even; benchmarks/README.md, "Bundles").
MIN_WORK = 512


def build(directory: Path | None = None, avx2: bool | None = None) -> Path:
    """The Linear library built (or found) in ``directory`` (default the cache), AVX2 where the CPU has it."""
    return native.build("linear", SOURCES, directory, avx2)


class Kernels:
    """The compiled library's three products, on contiguous float32 CPU tensors with a leading run axis."""

    def __init__(self, path: Path) -> None:
        self.path = path
        library = ctypes.CDLL(str(path))
        pointer, integer, size = ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t
        self._forward = library.qspirl_linear_forward_f32
        self._forward.argtypes = [pointer] * 5 + [integer, size, integer, integer]
        self._bmm = library.qspirl_bmm_f32
        self._bmm.argtypes = [pointer] * 4 + [integer, size, integer, integer]
        self._weight_grad = library.qspirl_linear_grad_weight_f32
        self._weight_grad.argtypes = [pointer] * 5 + [integer, size, integer, integer]

    @staticmethod
    def takes(*tensors: torch.Tensor) -> bool:
        """Whether these tensors can go through the kernels: float32 on the CPU."""
        return all(t.device.type == "cpu" and t.dtype == torch.float32 for t in tensors)

    def forward(self, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        """bias + x·Wᵀ (K, N, n) for x (K, N, k), W (K, n, k), bias (K, n), N a multiple of
        :data:`ROW_MULTIPLE`: ``torch.baddbmm``'s bits."""
        x, weight, bias = x.contiguous(), weight.contiguous(), bias.contiguous()
        runs, rows, inner = x.shape
        if rows % ROW_MULTIPLE:
            raise ValueError(f"the forward kernel takes rows in multiples of {ROW_MULTIPLE}, not {rows}")
        width = weight.shape[1]
        out = torch.empty(runs, rows, width)
        packed = torch.empty(inner * (width // 8 * 8) + 4 * inner)
        self._forward(x.data_ptr(), weight.data_ptr(), bias.data_ptr(), out.data_ptr(), packed.data_ptr(),
                      runs, rows, inner, width)  # fmt: skip
        return out

    def input_grad(self, grad: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
        """grad·W (K, N, k) for grad (K, N, n), W (K, n, k): ``torch.bmm``'s bits."""
        grad, weight = grad.contiguous(), weight.contiguous()
        runs, rows, inner = grad.shape
        width = weight.shape[2]
        out = torch.empty(runs, rows, width)
        packed = torch.empty(inner * ((width + 7) // 8 * 8))
        self._bmm(grad.data_ptr(), weight.data_ptr(), out.data_ptr(), packed.data_ptr(), runs, rows, inner, width)
        return out

    def weight_grad(self, x: torch.Tensor, grad: torch.Tensor) -> torch.Tensor:
        """xᵀ·grad (K, k, n) for x (K, N, k), grad (K, N, n): ``torch.bmm(x.transpose(1, 2), grad)``'s bits."""
        x, grad = x.contiguous(), grad.contiguous()
        runs, rows, inner = x.shape
        width = grad.shape[2]
        out = torch.empty(runs, inner, width)
        tail, part = torch.empty(rows * 8), torch.empty(inner * width)
        self._weight_grad(x.data_ptr(), grad.data_ptr(), out.data_ptr(), tail.data_ptr(), part.data_ptr(), runs, rows,
                          inner, width)  # fmt: skip
        return out


def enabled() -> bool:
    """Whether ``QSPIRL_LINEAR_KERNELS`` lets the native kernels run (anything but ``torch``)."""
    return native.enabled(SWITCH)


@functools.cache
def load() -> Kernels | None:
    """The kernels of this process, built on first use; None (logged once) where they cannot be built."""
    return native.load(build, Kernels, SWITCH, log, "the Linear layers run on torch")


def _bits(tensor: torch.Tensor) -> torch.Tensor:
    """A float32 tensor's bit patterns (so that −0 and +0 differ, as they do in a digest)."""
    return tensor.contiguous().view(torch.int32)


def _inputs(operation: str, rows: int, inner: int, width: int) -> tuple[torch.Tensor, ...]:
    """Random inputs of one Linear shape (N rows, inner k → width n) for :func:`agrees`, two runs, from a
    fixed seed; with a zero row (a zero column for the weight gradient) against negative factors, so that
    some sums are of −0 terms only and the sign of their zero shows."""
    generator = torch.Generator().manual_seed(rows * 1_000_003 + inner * 1_009 + width)
    if operation == "weight_grad":
        x = torch.randn(2, rows, inner, generator=generator)
        x[:, :, 0] = 0.0
        return x, -torch.randn(2, rows, width, generator=generator).abs()
    a = torch.randn(2, rows, inner if operation == "forward" else width, generator=generator)
    a[:, 0] = 0.0
    weight = -torch.randn(2, width, inner, generator=generator).abs()
    if operation == "forward":
        return a, weight, torch.randn(2, width, generator=generator)
    return a, weight


def torch_product(operation: str, *inputs: torch.Tensor) -> torch.Tensor:
    """``operation`` on torch's own product: the op autograd runs for a stacked Linear's ``baddbmm``."""
    if operation == "forward":
        x, weight, bias = inputs
        return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))
    if operation == "input_grad":
        grad, weight = inputs
        return torch.bmm(grad, weight)
    x, grad = inputs
    return torch.bmm(x.transpose(1, 2), grad)


@functools.cache
def agrees(operation: str, rows: int, inner: int, width: int) -> bool:
    """Whether the kernel of ``operation`` gives torch's bits at this shape (rows N, inner k, width n of
    the Linear k → n), on random inputs; checked once per process and shape."""
    kernels = load()
    if kernels is None or rows % ROW_MULTIPLE:
        return False
    with torch.inference_mode(False), torch.no_grad():
        inputs = _inputs(operation, rows, inner, width)
        ours = getattr(kernels, operation)(*inputs)
        same = torch.equal(_bits(ours), _bits(torch_product(operation, *inputs)))
    if not same:
        log.debug("the Linear kernel %s differs from torch at N=%d, %d → %d: torch runs it", operation, rows, inner,
                  width)  # fmt: skip
    return same


def shape_of(operation: str, *operands: torch.Tensor) -> tuple[int, int, int]:
    """(rows N, inner k, width n) of the Linear k → n whose ``operation`` takes these operands."""
    if operation == "forward":
        x, weight, _ = operands
        return x.shape[1], x.shape[2], weight.shape[1]
    if operation == "input_grad":
        grad, weight = operands
        return grad.shape[1], weight.shape[2], weight.shape[1]
    x, grad = operands
    return x.shape[1], x.shape[2], grad.shape[2]


def worth(x: torch.Tensor) -> bool:
    """Whether a Linear's input stack x (K, N, k) goes to the kernels: on, float32 on the CPU, N a multiple of
    :data:`ROW_MULTIPLE` and K·N at least :data:`MIN_WORK`."""
    runs, rows = x.shape[0], x.shape[1]
    return rows % ROW_MULTIPLE == 0 and runs * rows >= MIN_WORK and enabled() and Kernels.takes(x)


def kernels_for(operation: str, *operands: torch.Tensor) -> Kernels | None:
    """The kernels, where they are on and ``operation`` on these operands gives torch's bits: contiguous
    float32 CPU stacks (torch's order follows the operands' layout too) whose shape passed :func:`agrees`;
    else None."""
    if not enabled() or not Kernels.takes(*operands) or not all(t.is_contiguous() for t in operands):
        return None
    return load() if agrees(operation, *shape_of(operation, *operands)) else None


def product(operation: str, *operands: torch.Tensor) -> torch.Tensor:
    """``operation`` on the kernels where :func:`kernels_for` takes these operands, else on torch: the same bits."""
    kernels = kernels_for(operation, *operands)
    return getattr(kernels, operation)(*operands) if kernels else torch_product(operation, *operands)
