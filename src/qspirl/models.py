"""The Q-networks of SPEC §2 (MLP, SNN, QMLP, QSNN) behind one interface, built by one factory.

Every network maps one-hot states x (B, 29) to Q-values (B, 5) with ``forward(x, generator)``.
Spiking networks draw their Poisson input from the explicit ``generator`` and refuse to run
without one; dense networks ignore it. Hyperparameters are frozen dataclasses, one per agent,
validated on construction; :func:`build_params` turns a config mapping into one and
:func:`build_network` builds the network. The Q-table agent has no network and no hyperparameters.

Spiking layers are ``nn.Linear`` followed by snnTorch ``Synaptic`` neurons (threshold 1, reset by
subtraction, snnTorch's default) with decay factors α = exp(−Δt/τ_syn) and β = exp(−Δt/τ_mem) and
snnTorch's fast-sigmoid surrogate gradient (``surrogate.FastSigmoid``, slope 25, its default).
Their Linear layers are rescaled at construction so that every spiking layer fires for every
config of the paper's grid (see the comment above :func:`init_spiking_linear`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from itertools import pairwise
from typing import Any, ClassVar

import snntorch as snn
import torch
from snntorch import surrogate
from torch import nn

from qspirl.encoding import check_generator, poisson_encode, spike_probability
from qspirl.errors import ConfigError
from qspirl.state import COMPONENT_SIZES, NUM_STATES, ONE_HOT_DIM
from qspirl.vqc import BACKENDS, VQC

AGENTS: tuple[str, ...] = ("qtable", "mlp", "snn", "qmlp", "qsnn")
NETWORK_AGENTS: tuple[str, ...] = ("mlp", "snn", "qmlp", "qsnn")
N_ACTIONS: int = 5
#: Membrane threshold of every Synaptic neuron.
THRESHOLD: float = 1.0
#: Slope k of the fast-sigmoid surrogate dS/dU = 1 / (1 + k|U − θ|)^2 (snnTorch's default).
SURROGATE_SLOPE: float = 25.0
ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "tanh": nn.Tanh, "sigmoid": nn.Sigmoid}


def fast_sigmoid_spike(mem_shift: torch.Tensor) -> torch.Tensor:
    """Heaviside spike of U − θ with snnTorch's fast-sigmoid surrogate gradient (a picklable function)."""
    return surrogate.FastSigmoid.apply(mem_shift, SURROGATE_SLOPE)


# ----------------------------------------------------------------------------------------------
# Hyperparameters
# ----------------------------------------------------------------------------------------------


def _invalid(params: object, name: str, requirement: str) -> ConfigError:
    """The error for a hyperparameter value that breaks ``requirement``."""
    value = getattr(params, name)
    return ConfigError(f"hyperparameter {name}={value!r} is invalid for {params.agent}: {requirement}")


def _check_choice(params: object, name: str, choices: Sequence[str]) -> None:
    """Raise ConfigError unless the field is one of ``choices``."""
    if getattr(params, name) not in choices:
        raise _invalid(params, name, f"choose one of {', '.join(choices)}")


def _check_int(params: object, name: str, minimum: int) -> None:
    """Raise ConfigError unless the field is an int >= ``minimum``."""
    value = getattr(params, name)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _invalid(params, name, f"must be an integer >= {minimum}")


def _check_positive(params: object, name: str) -> None:
    """Raise ConfigError unless the field is a finite number > 0; store it as a float."""
    value = getattr(params, name)
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < math.inf:
        raise _invalid(params, name, "must be a finite number > 0")
    object.__setattr__(params, name, float(value))


@dataclass(frozen=True, kw_only=True)
class TableParams:
    """The Q-table agent has no network hyperparameters (its TD learning rate is a training value)."""

    agent: ClassVar[str] = "qtable"

    def to_dict(self) -> dict[str, Any]:
        """The config mapping that rebuilds these hyperparameters."""
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class DenseParams(TableParams):
    """MLP hyperparameters: the hidden activation (grid: relu, tanh, sigmoid) and width."""

    agent: ClassVar[str] = "mlp"
    activation: str = "relu"
    hidden: int = 30

    def __post_init__(self) -> None:
        """Validate every field."""
        _check_choice(self, "activation", tuple(ACTIVATIONS))
        _check_int(self, "hidden", 1)


@dataclass(frozen=True, kw_only=True)
class SpikingParams(TableParams):
    """SNN hyperparameters: Poisson f_max (Hz), T steps of Δt (s), time constants τ_mem, τ_syn (s), width."""

    agent: ClassVar[str] = "snn"
    f_max: float = 100.0
    num_steps: int = 10
    dt: float = 0.2
    tau_mem: float = 0.02
    tau_syn: float = 0.01
    hidden: int = 30

    def __post_init__(self) -> None:
        """Validate every field; numbers are stored as floats."""
        for name in ("f_max", "dt", "tau_mem", "tau_syn"):
            _check_positive(self, name)
        _check_int(self, "num_steps", 1)
        _check_int(self, "hidden", 1)

    @property
    def alpha(self) -> float:
        """Synaptic-current decay per step, exp(−Δt/τ_syn): the exact solution of dI/dt = −I/τ_syn."""
        return math.exp(-self.dt / self.tau_syn)

    @property
    def beta(self) -> float:
        """Membrane decay per step, exp(−Δt/τ_mem): the exact solution of dU/dt = −U/τ_mem."""
        return math.exp(-self.dt / self.tau_mem)

    @property
    def spike_probability(self) -> float:
        """Per-step spike probability of an active input channel (x_j = 1)."""
        return float(spike_probability(torch.tensor(1.0, dtype=torch.float64), self.f_max, self.dt))


@dataclass(frozen=True, kw_only=True)
class QuantumMixin:
    """The VQC's settings (paper: q = 8 qubits, L = 3 layers) and its simulator backend."""

    quantum_backend: str = "torch"
    n_qubits: int = 8
    n_layers: int = 3

    def check_quantum(self) -> None:
        """Validate the VQC fields."""
        _check_choice(self, "quantum_backend", BACKENDS)
        _check_int(self, "n_qubits", 2)
        _check_int(self, "n_layers", 1)


@dataclass(frozen=True, kw_only=True)
class QuantumDenseParams(DenseParams, QuantumMixin):
    """QMLP hyperparameters: the MLP ones with 35 hidden units, plus the VQC's."""

    agent: ClassVar[str] = "qmlp"
    hidden: int = 35

    def __post_init__(self) -> None:
        """Validate every field."""
        super().__post_init__()
        self.check_quantum()


@dataclass(frozen=True, kw_only=True)
class QuantumSpikingParams(SpikingParams, QuantumMixin):
    """QSNN hyperparameters: the SNN ones with 35 hidden units, plus the VQC's."""

    agent: ClassVar[str] = "qsnn"
    hidden: int = 35

    def __post_init__(self) -> None:
        """Validate every field."""
        super().__post_init__()
        self.check_quantum()


PARAMS: dict[str, type[TableParams]] = {
    "qtable": TableParams,
    "mlp": DenseParams,
    "snn": SpikingParams,
    "qmlp": QuantumDenseParams,
    "qsnn": QuantumSpikingParams,
}


def check_agent(agent: object) -> str:
    """Return ``agent`` if it names an agent, else raise ConfigError listing the choices."""
    if agent not in AGENTS:
        raise ConfigError(f"agent {agent!r} is unknown; choose one of {', '.join(AGENTS)}")
    return str(agent)


def build_params(agent: str, hparams: Mapping[str, Any] | None = None) -> TableParams:
    """The validated hyperparameter dataclass of ``agent``; missing keys take their defaults."""
    cls = PARAMS[check_agent(agent)]
    hparams = {} if hparams is None else dict(hparams)
    allowed = [field.name for field in fields(cls)]
    for key in hparams:
        if key not in allowed:
            raise ConfigError(
                f"hyperparameter {key!r} is unknown for {agent}; allowed: {', '.join(allowed) or '(none)'}"
            )
    return cls(**hparams)


# ----------------------------------------------------------------------------------------------
# Initialisation of spiking layers
# ----------------------------------------------------------------------------------------------
#
# Why: with Δt ≫ τ (e.g. Δt = 0.2 s, τ_mem = 0.02 s, β = e^−10) a Synaptic neuron barely
# integrates, so its membrane is about the present input current; a default nn.Linear
# (weights and bias uniform in ±1/√fan_in) fed with a one-hot spike vector gives currents well
# below the threshold 1. Measured with PyTorch's default init: the QSNN's second spiking layer
# is silent in 501 of the 540 grid configs, so its circuit sees r = 0 for every state. With
# Δt < τ the same weights are amplified instead, by up to G ≈ 9.6 over the grid (below).
#
# What: keep PyTorch's default draw (so a torch seed fixes the init as usual), then, per neuron,
#   1. centre its weight row to zero mean (excitation balanced by inhibition);
#   2. scale the row so that the input-driven current has standard deviation θ/G;
#   3. set the bias to θ/G minus the row's response to the mean input.
# G = synaptic_gain(α, β, T) is the Synaptic neuron's membrane, averaged over the T steps, for a
# constant unit input current and no reset (1 ≤ G ≤ 9.6 over the grid). So, whatever the config,
# every neuron's T-averaged membrane (before reset) is exactly θ at the mean input, and an input
# current one standard deviation away, held over the T steps, moves it by θ: each neuron sits at
# its threshold and fires for some states and not for others. The input statistics are known
# without data: a channel of a one-hot block of size n is active with probability 1/n and then
# spikes with probability p = 1 − exp(−f_max·Δt) per step; a hidden spiking layer's input is
# assumed to spike at HIDDEN_RATE (step 1 makes the bias insensitive to that guess).
# Measured over all 540 configs for the SNN and the QSNN (tests/test_models.py checks it): the
# mean rate of each spiking layer lies in 0.09–0.41, every neuron's mean rate in 0.07–0.55.

#: Assumed spike probability per step of a hidden spiking layer, used to initialise the next one.
HIDDEN_RATE: float = 0.3


def synaptic_gain(alpha: float, beta: float, num_steps: int) -> float:
    """Mean over T steps of a Synaptic neuron's membrane under a constant unit current, no reset."""
    syn = mem = total = 0.0
    for _ in range(num_steps):
        syn = alpha * syn + 1.0
        mem = beta * mem + syn
        total += mem
    return total / num_steps


def one_hot_input_rates(p: float) -> torch.Tensor:
    """Expected per-step spike probability of each of the 29 encoder channels for a random state."""
    return torch.cat([torch.full((size,), p / size) for size in COMPONENT_SIZES])


def init_spiking_linear(linear: nn.Linear, input_rates: torch.Tensor, gain: float) -> None:
    """Rescale a default-initialised Linear so its neurons' mean membrane sits at the threshold."""
    target = THRESHOLD / gain
    variance = input_rates * (1.0 - input_rates)
    with torch.no_grad():
        weight = linear.weight - linear.weight.mean(dim=1, keepdim=True)
        spread = (weight.square() * variance).sum(dim=1, keepdim=True).sqrt()
        weight = weight * (target / spread)
        linear.weight.copy_(weight)
        linear.bias.copy_(target - weight @ input_rates)


# ----------------------------------------------------------------------------------------------
# Networks
# ----------------------------------------------------------------------------------------------


def check_states(x: torch.Tensor) -> torch.Tensor:
    """Return x if it is a floating (B, 29) batch of encoded states, else raise ValueError."""
    if not isinstance(x, torch.Tensor) or x.ndim != 2 or x.shape[1] != ONE_HOT_DIM or not x.is_floating_point():
        shape = tuple(x.shape) if isinstance(x, torch.Tensor) else type(x).__name__
        raise ValueError(f"states must be a floating tensor of shape (batch, {ONE_HOT_DIM}), got {shape}")
    return x


class QNetwork(nn.Module):
    """A Q-network: ``forward(x (B, 29), generator=None) -> Q (B, 5)``."""

    is_spiking: ClassVar[bool] = False

    def __init__(self, hparams: TableParams) -> None:
        super().__init__()
        self.hparams = hparams
        self.agent = hparams.agent

    def extra_repr(self) -> str:
        """Shown by print(module)."""
        return f"agent={self.agent!r}, hparams={self.hparams}"


def _dense_head(width_in: int, hidden: int, activation: str) -> nn.Sequential:
    """Linear width_in → hidden, activation, Linear hidden → 5."""
    return nn.Sequential(nn.Linear(width_in, hidden), ACTIVATIONS[activation](), nn.Linear(hidden, N_ACTIONS))


class MLP(QNetwork):
    """29 → h → h → 5 with the chosen activation after each hidden layer."""

    def __init__(self, hparams: DenseParams) -> None:
        super().__init__(hparams)
        h = hparams.hidden
        act = ACTIVATIONS[hparams.activation]
        self.layers = nn.Sequential(nn.Linear(ONE_HOT_DIM, h), act(), nn.Linear(h, h), act(), nn.Linear(h, N_ACTIONS))

    def forward(self, x: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Q-values (B, 5); ``generator`` is unused (the network is deterministic)."""
        return self.layers(check_states(x))


class QMLP(QNetwork):
    """Linear 29 → h, activation, Linear h → q, VQC, Linear q → h, activation, Linear h → 5."""

    def __init__(self, hparams: QuantumDenseParams) -> None:
        super().__init__(hparams)
        h, q = hparams.hidden, hparams.n_qubits
        act = ACTIVATIONS[hparams.activation]
        self.pre = nn.Sequential(nn.Linear(ONE_HOT_DIM, h), act(), nn.Linear(h, q))
        self.vqc = VQC(n_qubits=q, n_layers=hparams.n_layers, backend=hparams.quantum_backend)
        self.post = _dense_head(q, h, hparams.activation)

    def forward(self, x: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Q-values (B, 5); ``generator`` is unused (the network is deterministic)."""
        return self.post(self.vqc(self.pre(check_states(x))))


class SpikingStack(nn.Module):
    """Poisson encoder, then Linear + Synaptic LIF layers; returns each layer's spike rate over T."""

    def __init__(self, widths: Sequence[int], hparams: SpikingParams) -> None:
        super().__init__()
        self.hparams = hparams
        self.linears = nn.ModuleList(nn.Linear(a, b) for a, b in pairwise(widths))
        self.neurons = nn.ModuleList(
            snn.Synaptic(
                alpha=hparams.alpha,
                beta=hparams.beta,
                threshold=THRESHOLD,
                spike_grad=fast_sigmoid_spike,
            )
            for _ in self.linears
        )
        gain = synaptic_gain(hparams.alpha, hparams.beta, hparams.num_steps)
        rates = one_hot_input_rates(hparams.spike_probability)
        for linear in self.linears:
            init_spiking_linear(linear, rates, gain)
            rates = torch.full((linear.out_features,), HIDDEN_RATE)

    def forward(self, x: torch.Tensor, generator: torch.Generator) -> list[torch.Tensor]:
        """Mean firing rate per neuron (B, n) of each spiking layer, for states x (B, 29)."""
        hp = self.hparams
        spikes = poisson_encode(x, hp.f_max, hp.dt, hp.num_steps, generator)  # (T, B, 29)
        rates = []
        for linear, neuron in zip(self.linears, self.neurons, strict=True):
            spikes = run_synaptic(neuron, linear(spikes))  # one matmul for all T steps
            rates.append(spikes.mean(dim=0))
        return rates


def run_synaptic(neuron: snn.Synaptic, current: torch.Tensor) -> torch.Tensor:
    """Spikes (T, B, n) of a Synaptic layer driven by ``current`` (T, B, n), starting from rest.

    The update is ``snn.Synaptic.forward``'s own (reset by subtraction of the previous step's
    spike, detached; the fast-sigmoid surrogate gradient), run over T on whole-batch tensors by
    :class:`_SynapticBPTT`. Calling the module once per step gives the same numbers but costs
    several times more per training step, and it keeps the last state (with its autograd graph)
    in module buffers, which breaks ``copy.deepcopy`` after a forward. tests/test_models.py
    checks spikes and gradients against the module.
    """
    alpha, beta = neuron.alpha.clamp(0, 1), neuron.beta.clamp(0, 1)
    return _SynapticBPTT.apply(current, alpha, beta, neuron.threshold, SURROGATE_SLOPE)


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
    """``matrix`` with entries below its dtype's smallest normal number set to 0 (entries are ≥ 0)."""
    return torch.where(matrix >= torch.finfo(matrix.dtype).tiny, matrix, 0.0)


@functools.lru_cache(maxsize=64)
def _synaptic_kernel(alpha: float, beta: float, steps: int, dtype: torch.dtype) -> torch.Tensor:
    """D_β D_α: the membrane without resets is w = D_β D_α I. Cached: a network asks for the same
    one at every call, and building it costs about as much as a small layer's whole loop."""
    with torch.inference_mode(False):  # the cached tensor also serves recorded forward passes
        return _without_subnormals(_decay_matrix(beta, steps, dtype) @ _decay_matrix(alpha, steps, dtype))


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
    """

    @staticmethod
    def forward(ctx, current, alpha, beta, threshold, slope):
        kernel = _synaptic_kernel(float(alpha), float(beta), current.shape[0], current.dtype)
        drive = (kernel @ current.flatten(1)).view_as(current).div_(threshold).sub_(1)  # w_t/θ − 1
        resets = torch.zeros_like(current)  # r_t
        spikes = torch.empty_like(current)
        torch.gt(drive[0], 0, out=spikes[0])
        for t in range(1, current.shape[0]):
            torch.addcmul(spikes[t - 1], resets[t - 1], beta, out=resets[t])
            torch.gt(drive[t], resets[t], out=spikes[t])
        ctx.save_for_backward(drive.sub_(resets).mul_(threshold), kernel)  # mem_t − θ
        ctx.slope = slope
        return spikes

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_spikes):
        shifted, kernel = ctx.saved_tensors
        grad_drive = grad_spikes / (ctx.slope * shifted.abs() + 1.0) ** 2
        return (kernel.T @ grad_drive.flatten(1)).view_as(grad_spikes), None, None, None, None


class SpikingNetwork(QNetwork):
    """Base of the spiking networks: they need a generator and expose their spike rates."""

    is_spiking: ClassVar[bool] = True
    stack: SpikingStack

    def spike_rates(self, x: torch.Tensor, generator: torch.Generator) -> list[torch.Tensor]:
        """Mean firing rate per neuron (B, n) of each spiking layer, in order."""
        check_generator(generator, f"the {self.agent} network")
        return self.stack(check_states(x), generator)

    def readout(self, rates: torch.Tensor) -> torch.Tensor:
        """Q-values from the last spiking layer's rates."""
        raise NotImplementedError

    def forward(self, x: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Q-values (B, 5) for one Poisson realisation drawn from ``generator``."""
        return self.readout(self.spike_rates(x, generator)[-1])


class SNN(SpikingNetwork):
    """Poisson encoder; Linear 29 → h + LIF; Linear h → h + LIF; mean over T; Linear h → 5."""

    def __init__(self, hparams: SpikingParams) -> None:
        super().__init__(hparams)
        h = hparams.hidden
        self.stack = SpikingStack((ONE_HOT_DIM, h, h), hparams)
        self.head = nn.Linear(h, N_ACTIONS)

    def readout(self, rates: torch.Tensor) -> torch.Tensor:
        """Linear h → 5 on the rates."""
        return self.head(rates)


class QSNN(SpikingNetwork):
    """Poisson encoder; Linear 29 → h + LIF; Linear h → q + LIF; mean over T; VQC; Linear q → h, ReLU, → 5."""

    def __init__(self, hparams: QuantumSpikingParams) -> None:
        super().__init__(hparams)
        h, q = hparams.hidden, hparams.n_qubits
        self.stack = SpikingStack((ONE_HOT_DIM, h, q), hparams)
        self.vqc = VQC(n_qubits=q, n_layers=hparams.n_layers, backend=hparams.quantum_backend)
        self.post = _dense_head(q, h, "relu")

    def readout(self, rates: torch.Tensor) -> torch.Tensor:
        """The VQC on the rates r ∈ [0, 1]^q, then the classical head."""
        return self.head(self.vqc(rates))

    def circuit_inputs(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """The VQC's inputs (B, q): the last spiking layer's rates, for one Poisson realisation."""
        return self.spike_rates(x, generator)[-1]

    def head(self, expvals: torch.Tensor) -> torch.Tensor:
        """Q-values (B, 5) from the VQC's outputs ⟨Z_i⟩ (B, q): the classical layers after the circuit.

        Split out so that the hardware run (SPEC §7) can feed it ⟨Z_i⟩ measured on a backend.
        """
        return self.post(expvals)


NETWORKS: dict[str, type[QNetwork]] = {"mlp": MLP, "snn": SNN, "qmlp": QMLP, "qsnn": QSNN}


def build_network(agent: str, hparams: Mapping[str, Any] | None = None) -> QNetwork:
    """The network of ``agent`` with validated hyperparameters; initialised from torch's global RNG."""
    if check_agent(agent) not in NETWORKS:
        raise ConfigError(
            f"agent {agent!r} is a table, not a network; build_network takes one of {', '.join(NETWORK_AGENTS)}"
        )
    return NETWORKS[agent](build_params(agent, hparams))


def count_parameters(module: nn.Module) -> int:
    """Number of trainable scalars in ``module``."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


def parameter_counts() -> dict[str, int]:
    """Trainable parameters of every agent at its default hyperparameters (Q-table: its entries)."""
    counts = {"qtable": NUM_STATES * N_ACTIONS}
    with torch.random.fork_rng(devices=[]):  # building draws weights: leave the caller's RNG alone
        for agent in NETWORK_AGENTS:
            counts[agent] = count_parameters(build_network(agent, {}))
    return counts
