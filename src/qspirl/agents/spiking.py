"""The two spiking neuron models of the SNN and QSNN layers (paper §III-B), run over T time steps.

Both are leaky integrate-and-fire neurons with a synaptic current, threshold θ = 1, starting at rest
and driven by an input current I (T, B, n) (a Linear layer applied to the input spikes of all T
steps at once):

* ``norse`` (the authors'): Norse 1.1.0's ``LIFCell`` with its default Euler step of 1 ms
  (:data:`NORSE_DT`), whatever the encoder's Δt; reset to zero, SuperSpike surrogate gradient,
  which flows through the reset as in Norse (``reset: graph``) or not (``reset: detached``, one of
  :data:`NORSE_RESETS`). Run by :class:`NorseLIF`.
* ``exact``: snnTorch's ``Synaptic`` with the exact decay factors α = exp(−Δt/τ_syn) and
  β = exp(−Δt/τ_mem) of the encoder's step Δt; reset by subtraction, fast-sigmoid surrogate.
  Run by :func:`run_synaptic`.

Between resets both recursions are linear, so each is computed as one (T, T) decay-matrix matmul
for all steps, then a loop over T that carries only what the resets change, with a hand-written
backpropagation through time (:class:`_NorseBPTT`, :class:`_SynapticBPTT`). tests/unit/agents/test_networks.py
checks the first against Norse's own ``LIFCell`` and a float64 step-by-step implementation of its
equations with autograd, the second against snnTorch's ``Synaptic``. On the CPU the first runs on
native kernels (:mod:`qspirl.agents.lif_native`) that give its torch path's bits
(:func:`norse_forward`, :func:`norse_backward`). :func:`norse_gain` and
:func:`synaptic_gain` give each neuron's mean membrane under a constant unit current, which the
firing initialisation of the layers uses.
"""

from __future__ import annotations

import functools
import logging

import snntorch as snn
import torch
from snntorch import surrogate
from torch import nn

from . import lif_native, native
from .hparams import NORSE_RESETS

log = logging.getLogger(__name__)

#: Membrane threshold θ of every spiking neuron.
THRESHOLD: float = 1.0
#: Slope k of the fast-sigmoid surrogate dS/dU = 1 / (1 + k|U − θ|)^2 (snnTorch's default).
SURROGATE_SLOPE: float = 25.0
#: Integration step (s) of Norse's ``LIFCell`` (its default), used whatever the encoder's Δt.
NORSE_DT: float = 0.001


def fast_sigmoid_spike(mem_shift: torch.Tensor) -> torch.Tensor:
    """Heaviside spike of U − θ with snnTorch's fast-sigmoid surrogate gradient (a picklable function)."""
    return surrogate.FastSigmoid.apply(mem_shift, SURROGATE_SLOPE)


# ----------------------------------------------------------------------------------------------
# Gains: the mean membrane under a constant unit current, no reset
# ----------------------------------------------------------------------------------------------


def synaptic_gain(alpha: float, beta: float, num_steps: int) -> float:
    """Mean over T steps of a Synaptic neuron's membrane under a constant unit current, no reset."""
    syn = mem = total = 0.0
    for _ in range(num_steps):
        syn = alpha * syn + 1.0
        mem = beta * mem + syn
        total += mem
    return total / num_steps


def norse_gain(tau_mem: float, tau_syn: float, num_steps: int) -> float:
    """Mean over T steps of the Norse LIF membrane (before reset) under a constant unit current, no reset."""
    current = mem = total = 0.0
    for _ in range(num_steps):
        current += 1.0
        mem += NORSE_DT / tau_mem * ((0.0 - mem) + current)
        current -= NORSE_DT / tau_syn * current
        total += mem
    return total / num_steps


# ----------------------------------------------------------------------------------------------
# Decay matrices
# ----------------------------------------------------------------------------------------------


def _decay_matrix(rate: float, steps: int, dtype: torch.dtype) -> torch.Tensor:
    """(T, T) lower-triangular D with D[t, τ] = rate^(t−τ) for τ ≤ t: y_t = rate·y_{t−1} + u_t is y = D u.

    Powers below the dtype's smallest normal number are set to 0: they change no sum by more than
    that, and subnormal operands make a CPU matmul many times slower (e.g. α = e^{-10} from
    Δt = 0.1, τ_syn = 0.01 reaches them at lag 9 in float32).
    """
    lag = torch.arange(steps)[:, None] - torch.arange(steps)[None, :]
    powers = torch.tensor(rate, dtype=dtype) ** lag.clamp(min=0).to(dtype)
    return _without_subnormals(torch.where(lag >= 0, powers, 0.0))


def _without_subnormals(matrix: torch.Tensor) -> torch.Tensor:
    """``matrix`` with entries of magnitude below its dtype's smallest normal number set to 0."""
    return torch.where(matrix.abs() >= torch.finfo(matrix.dtype).tiny, matrix, 0.0)


@functools.lru_cache(maxsize=64)
def _synaptic_kernel(alpha: float, beta: float, steps: int, dtype: torch.dtype) -> torch.Tensor:
    """D_β D_α: the membrane without resets is w = D_β D_α I. Cached: a network asks for the same
    one at every call, and building it costs about as much as a small layer's whole loop."""
    with torch.inference_mode(False):  # the cached tensor also serves recorded forward passes
        return _without_subnormals(_decay_matrix(beta, steps, dtype) @ _decay_matrix(alpha, steps, dtype))


@functools.lru_cache(maxsize=64)
def _norse_kernel(mem_rate: float, syn_rate: float, steps: int, dtype: torch.dtype) -> torch.Tensor:
    """a·D_{1−b}: the membrane's drive a·j_t of :class:`_NorseBPTT` is a·D_{1−b} I. Cached as above."""
    with torch.inference_mode(False):
        return _without_subnormals(mem_rate * _decay_matrix(1.0 - syn_rate, steps, dtype))


# ----------------------------------------------------------------------------------------------
# The Norse LIF neuron (neuron: norse)
# ----------------------------------------------------------------------------------------------


def norse_rates(tau_mem: float, tau_syn: float) -> tuple[float, float]:
    """The per-step rates a = Δt/τ_mem and b = Δt/τ_syn of Norse's step at Δt = 1 ms."""
    return NORSE_DT / tau_mem, NORSE_DT / tau_syn


def norse_constants(
    tau_mem: float, tau_syn: float, steps: int, dtype: torch.dtype
) -> tuple[torch.Tensor, torch.Tensor]:
    """The (T, T) drive kernel a·D_{1−b} and the membrane's leak 1 − a of :class:`_NorseBPTT`."""
    mem_rate, syn_rate = norse_rates(tau_mem, tau_syn)
    return _norse_kernel(mem_rate, syn_rate, steps, dtype), torch.tensor(1.0 - mem_rate, dtype=dtype)


def synaptic_constants(alpha: float, beta: float, steps: int, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
    """The (T, T) kernel D_β D_α and the reset decay β of :class:`_SynapticBPTT`."""
    return _synaptic_kernel(float(alpha), float(beta), steps, dtype), torch.tensor(float(beta), dtype=dtype)


class NorseLIF(nn.Module):
    """A layer of Norse 1.1.0 ``LIFCell`` neurons at its default 1 ms step (v_leak = v_reset = 0, θ = 1).

    ``forward(current (T, B, n)) -> spikes (T, B, n)``, from rest, by :class:`_NorseBPTT`. It has
    no parameters and no buffers; a = 1 ms/τ_mem and b = 1 ms/τ_syn are its per-step rates, and
    ``reset`` (one of :data:`NORSE_RESETS`) says whether the reset passes gradient.
    """

    def __init__(self, tau_mem: float, tau_syn: float, reset: str = "graph") -> None:
        super().__init__()
        if reset not in NORSE_RESETS:
            raise ValueError(f"unknown Norse reset {reset!r}: choose one of {', '.join(NORSE_RESETS)}")
        self.tau_mem = tau_mem
        self.tau_syn = tau_syn
        self.reset = reset
        self.mem_rate, self.syn_rate = norse_rates(tau_mem, tau_syn)

    def forward(self, current: torch.Tensor) -> torch.Tensor:
        """Spikes (T, B, n) of 0.0/1.0 in ``current``'s dtype."""
        kernel, leak = norse_constants(self.tau_mem, self.tau_syn, current.shape[0], current.dtype)
        runs = current.flatten(1)[None]  # a stack of one run: (1, T, B·n)
        spikes = _NorseBPTT.apply(runs, kernel[None], leak.view(1, 1), self.reset == "graph")
        return spikes[0].view_as(current)

    def extra_repr(self) -> str:
        """Shown by print(module)."""
        return f"tau_mem={self.tau_mem}, tau_syn={self.tau_syn}, dt={NORSE_DT}, reset={self.reset!r}"


class _NorseBPTT(torch.autograd.Function):
    """Norse's LIF recursion with a hand-written backpropagation through time.

    Norse's step (i += I_t; v += a·((0 − v) + i); i −= b·i; z = H(v − θ); v = (1 − z)·v) is, with
    j_t the current after its jump and u_t the membrane before the reset,

        j_t = (1−b)·j_{t−1} + I_t,   u_t = (1−a)·v_{t−1} + a·j_t,   z_t = H(u_t − θ),
        v_t = k_t·u_t with k_t = 1 − z_t = [u_t ≤ θ],   j_0 = v_0 = 0.

    The current part is one matmul, a·j = (a·D_{1−b}) I, so the loop over T carries only the
    membrane, two small kernels a step: u_t = a·j_t + (1−a)·k_{t−1}·u_{t−1} and k_t = [u_t ≤ θ].

    Backward, with SuperSpike's surrogate as Norse 1.1.0 computes it, σ'(x) = 1/(|x| + 1)² (its
    ``alpha`` unused): v_t = (1 − z_t)·u_t passes ∂v_t/∂u_t = c_t to the membrane, with
    c_t = k_t − u_t·σ'(u_t − θ) when the gradient flows through z_t (``graph``, Norse's
    ``lif_feed_forward_step``) and c_t = k_t when z_t is a constant there (``detached``). The
    gradient g_t = ∂L/∂u_t obeys, backwards in time,

        g_t = σ'(u_t − θ)·∂L/∂z_t + (1−a)·c_t·g_{t+1},   g_{T+1} = 0,

    one kernel a step, and ∂L/∂I = (a·D_{1−b})ᵀ g, again one matmul.

    Runs are stacked on a leading axis: ``current`` (K, T, M), ``kernel`` (K, T, T) and ``leak``
    (K, 1) hold each run's own, so one call serves a bundle of runs (:mod:`qspirl.agents.stacked`).
    """

    @staticmethod
    def forward(ctx, current, kernel, leak, reset_in_graph):
        kernels = _native_lif(current)
        membrane, spikes = (kernels.forward if kernels else norse_forward)(current, kernel, leak)
        ctx.save_for_backward(membrane, spikes, kernel, leak)
        ctx.reset_in_graph = reset_in_graph
        return spikes

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_spikes):
        membrane, spikes, kernel, leak = ctx.saved_tensors
        kernels = _native_lif(membrane)
        grad = (kernels.backward if kernels else norse_backward)(
            membrane, spikes, grad_spikes, kernel, leak, ctx.reset_in_graph
        )
        return grad, None, None, None


def norse_forward(current: torch.Tensor, kernel: torch.Tensor, leak: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(membrane u_t, spikes z_t) (K, T, M) of :class:`_NorseBPTT`'s recursion, on torch operations."""
    membrane = torch.bmm(kernel, current)  # a·j_t, then u_t in place
    keep = torch.empty_like(current)  # k_t
    torch.le(membrane[:, 0], THRESHOLD, out=keep[:, 0])
    for t in range(1, current.shape[1]):
        membrane[:, t].addcmul_(leak * membrane[:, t - 1], keep[:, t - 1])
        torch.le(membrane[:, t], THRESHOLD, out=keep[:, t])
    return membrane, keep.neg_().add_(1.0)  # z_t = 1 − k_t, in place


def norse_backward(
    membrane: torch.Tensor,
    spikes: torch.Tensor,
    grad_spikes: torch.Tensor,
    kernel: torch.Tensor,
    leak: torch.Tensor,
    reset_in_graph: bool,
) -> torch.Tensor:
    """∂L/∂I (K, T, M) of :class:`_NorseBPTT` from ∂L/∂z, on torch operations."""
    keep = 1.0 - spikes  # k_t
    surrogate = ((membrane - THRESHOLD).abs() + 1.0).pow_(-2)  # σ'(u_t − θ)
    carry = keep.addcmul(membrane, surrogate, value=-1.0) if reset_in_graph else keep  # c_t
    grad = grad_spikes * surrogate  # σ'(u_t − θ)·∂L/∂z_t, then g_t
    for t in range(grad.shape[1] - 2, -1, -1):
        grad[:, t].addcmul_(leak * carry[:, t], grad[:, t + 1])
    return torch.bmm(kernel.transpose(1, 2), grad)


def _native_lif(current: torch.Tensor) -> lif_native.Kernels | None:
    """The native LIF kernels (:mod:`qspirl.agents.lif_native`) where they take this tensor, else None."""
    if not lif_native.enabled() or not lif_native.Kernels.takes(current):
        return None
    return _checked_lif_kernels()


@functools.cache
def _checked_lif_kernels() -> lif_native.Kernels | None:
    """The native LIF kernels once they have reproduced the torch path's bits on a random layer, both
    resets (one check per process, a millisecond); None, with a warning, if they cannot be built or differ."""
    kernels = lif_native.load()
    if kernels is None:
        return None
    with torch.inference_mode(False), torch.no_grad():
        generator = torch.Generator().manual_seed(0)
        current = torch.randn(2, 7, 80, generator=generator) * 3
        grad_spikes = torch.randn(current.shape, generator=generator)
        kernel, leak = norse_constants(0.02, 0.01, 7, current.dtype)
        kernel, leak = kernel.expand(2, 7, 7), leak.view(1, 1).expand(2, 1)
        expected = norse_forward(current, kernel, leak)
        same = all(torch.equal(a, b) for a, b in zip(kernels.forward(current, kernel, leak), expected, strict=True))
        for graph in (True, False):
            native_grad = kernels.backward(*expected, grad_spikes, kernel, leak, graph)
            same = same and torch.equal(native_grad, norse_backward(*expected, grad_spikes, kernel, leak, graph))
    if not same:
        native.warn_mismatch(log, "the LIF layers' native kernels", kernels.path, "the torch path")
        return None
    return kernels


# ----------------------------------------------------------------------------------------------
# The snnTorch Synaptic neuron (neuron: exact)
# ----------------------------------------------------------------------------------------------


def run_synaptic(neuron: snn.Synaptic, current: torch.Tensor) -> torch.Tensor:
    """Spikes (T, B, n) of a Synaptic layer driven by ``current`` (T, B, n), starting from rest.

    The update is ``snn.Synaptic.forward``'s own (reset by subtraction of the previous step's
    spike, detached; the fast-sigmoid surrogate gradient), run over T on whole-batch tensors by
    :class:`_SynapticBPTT`. Calling the module once per step gives the same numbers but costs
    several times more per training step, and it keeps the last state (with its autograd graph)
    in module buffers, which breaks ``copy.deepcopy`` after a forward. tests/unit/agents/test_networks.py
    checks spikes and gradients against the module.
    """
    kernel, beta = synaptic_constants(
        neuron.alpha.clamp(0, 1), neuron.beta.clamp(0, 1), current.shape[0], current.dtype
    )
    runs = current.flatten(1)[None]  # a stack of one run: (1, T, B·n)
    spikes = _SynapticBPTT.apply(runs, kernel[None], beta.view(1, 1), neuron.threshold, SURROGATE_SLOPE)
    return spikes[0].view_as(current)


class _SynapticBPTT(torch.autograd.Function):
    """The Synaptic recursion with a hand-written backpropagation through time.

    Recursion: syn_t = α·syn_{t−1} + I_t, mem_t = β·mem_{t−1} + syn_t − θ·s_{t−1}, s_t = H(mem_t − θ).
    Its linear part is one matmul: mem_t = w_t − θ·r_t with w = D_β D_α I (the membrane without
    resets) and r_t = β·r_{t−1} + s_{t−1}, so the loop over T carries only the resets, in units of
    θ: r_t = s_{t−1} + β·r_{t−1} and s_t = [w_t/θ − 1 > r_t], two small kernels a step (the
    recursion as written takes ten).
    Backward, with the surrogate σ'(u) = 1/(1 + k|u|)² and no gradient through the reset (as
    snnTorch): g_I = (D_β D_α)ᵀ (g_s·σ'(mem − θ)), again one matmul. Autograd recording every step
    keeps ~10 tensors a step and launches ~3× the kernels of the stepwise loop this replaced, which
    was itself ~1.4× slower per T = 20 SNN update than this.

    Runs are stacked on a leading axis as in :class:`_NorseBPTT`: ``current`` (K, T, M), ``kernel``
    (K, T, T), ``beta`` (K, 1).
    """

    @staticmethod
    def forward(ctx, current, kernel, beta, threshold, slope):
        drive = torch.bmm(kernel, current).div_(threshold).sub_(1)  # w_t/θ − 1
        resets = torch.zeros_like(current)  # r_t
        spikes = torch.empty_like(current)
        torch.gt(drive[:, 0], 0, out=spikes[:, 0])
        for t in range(1, current.shape[1]):
            torch.addcmul(spikes[:, t - 1], resets[:, t - 1], beta, out=resets[:, t])
            torch.gt(drive[:, t], resets[:, t], out=spikes[:, t])
        ctx.save_for_backward(drive.sub_(resets).mul_(threshold), kernel)  # mem_t − θ
        ctx.slope = slope
        return spikes

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_spikes):
        shifted, kernel = ctx.saved_tensors
        grad_drive = grad_spikes / (ctx.slope * shifted.abs() + 1.0) ** 2
        return torch.bmm(kernel.transpose(1, 2), grad_drive), None, None, None, None
