"""The Q-networks of the paper (§III-B: MLP, SNN, QMLP, QSNN) behind one interface, built by one factory.

Every network maps one-hot states x (B, 29) to Q-values (B, 5) with ``forward(x, generator)``.
Spiking networks draw their Poisson input from the explicit ``generator`` and refuse to run
without one; dense networks ignore it. A spiking network's forward is
``forward_spikes(encode(x, generator))``, so stored input spike trains can be replayed.
Hyperparameters are frozen dataclasses, one per agent, validated on construction (they live in
:mod:`qspirl.agents.hparams`, which needs no torch); :func:`build_params` turns a config mapping into one
and :func:`build_network` builds the network.
The Q-table agent has no network and no hyperparameters.

Spiking layers are ``nn.Linear`` followed by LIF neurons with a synaptic current and threshold 1
(paper §III-B), of one of two models (hyperparameter ``neuron``, see :mod:`qspirl.agents.spiking`):
``norse`` (default), the authors' Norse ``LIFCell``, an Euler step of 1 ms whatever the encoder's
Δt, reset to zero, SuperSpike surrogate gradient, through the reset (``norse_reset: graph``,
default, as Norse) or not (``detached``); or ``exact``, snnTorch ``Synaptic`` neurons with
decay factors α = exp(−Δt/τ_syn) and β = exp(−Δt/τ_mem), reset by subtraction, snnTorch's
fast-sigmoid surrogate gradient (slope 25). ``init: torch`` (default, the authors') keeps
PyTorch's default Linear layers; with ``init: firing`` they are rescaled at construction so that
every spiking layer fires for every config of the paper's grid (see the comment above
:func:`init_spiking_linear`). The last spiking layer's spikes reach the readout as their mean over
T (``readout: mean``, default, the paper's text) or their maximum over T (``max``, the authors' code).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import pairwise
from typing import Any, ClassVar

import snntorch as snn
import torch
from torch import nn

from ..constants import NUM_ACTIONS
from ..env.state import COMPONENT_SIZES, NUM_STATES, ONE_HOT_DIM
from ..errors import ConfigError
from .encoding import check_generator, poisson_encode

# The hyperparameters live in the light qspirl.agents.hparams (planning validates them without torch).
from .hparams import (
    ACTIVATION_NAMES,
    NETWORK_AGENTS,
    DenseParams,
    QuantumDenseParams,
    QuantumSpikingParams,
    SpikingParams,
    TableParams,
    build_params,
    check_agent,
)
from .spiking import THRESHOLD, NorseLIF, fast_sigmoid_spike, norse_gain, run_synaptic, synaptic_gain
from .vqc import VQC

#: Hidden activation name → its module.
ACTIVATIONS: dict[str, type[nn.Module]] = dict(zip(ACTIVATION_NAMES, (nn.ReLU, nn.Tanh, nn.Sigmoid), strict=True))

# ----------------------------------------------------------------------------------------------
# Initialisation of spiking layers
# ----------------------------------------------------------------------------------------------
#
# Why: a default nn.Linear (weights and bias uniform in ±1/√fan_in) fed with a one-hot spike
# vector gives currents that seldom bring either neuron model to the threshold 1. With the
# ``exact`` neuron and Δt ≫ τ (e.g. Δt = 0.2 s, τ_mem = 0.02 s, β = e^−10) the neuron barely
# integrates, so its membrane is about the present input current, well below the threshold;
# measured with PyTorch's default init, the QSNN's second spiking layer is silent in 501 of the
# 540 grid configs. With the ``norse`` neuron (1 ms steps, so T ≤ 30 steps span at most 30 ms)
# the membrane has too little time to charge: the QSNN's second layer is silent for every config
# with T ≤ 10 (the paper's selected ones included) and in 457 of the 540 (tests/unit/agents/test_networks.py
# checks both).
#
# What (``init: firing``): keep PyTorch's default draw (so a torch seed fixes the init as usual),
# then, per neuron,
#   1. centre its weight row to zero mean (excitation balanced by inhibition);
#   2. scale the row so that the input-driven current has standard deviation θ/G;
#   3. set the bias to θ/G minus the row's response to the mean input.
# G is the neuron model's membrane, averaged over the T steps, for a constant unit input current
# and no reset: synaptic_gain(α, β, T) for ``exact`` (1 ≤ G ≤ 9.6 over the grid), norse_gain(τ_mem,
# τ_syn, T) for ``norse`` (0.14 ≤ G ≤ 6.3). So, whatever the config, every neuron's T-averaged
# membrane (before reset) is exactly θ at the mean input, and an input current one standard
# deviation away, held over the T steps, moves it by θ: each neuron sits at its threshold and
# fires for some states and not for others. The input statistics are known without data: a
# channel of a one-hot block of size n is active with probability 1/n and then spikes with
# probability p = 1 − exp(−f_max·Δt) per step; a hidden spiking layer's input is assumed to spike
# at HIDDEN_RATES[neuron], about the median rate of a first spiking layer over the grid (measured
# 0.34 for ``exact``, 0.14 for ``norse``; with 0.3 the ``norse`` QSNN's Q-values barely depend
# on the state for some T = 30 configs); step 1 makes the bias insensitive to that guess.
# Measured over all 540 configs for the SNN and the QSNN (tests/unit/agents/test_networks.py checks it): the
# mean rate of each spiking layer lies in 0.09–0.41 for ``exact`` (every neuron's in 0.07–0.55),
# in 0.06–0.32 for ``norse`` (every neuron's in 0.05–0.41).

#: Assumed spike probability per step of a hidden spiking layer, per neuron model, used to
#: initialise the next one.
HIDDEN_RATES: dict[str, float] = {"norse": 0.15, "exact": 0.3}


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
    return nn.Sequential(nn.Linear(width_in, hidden), ACTIVATIONS[activation](), nn.Linear(hidden, NUM_ACTIONS))


class MLP(QNetwork):
    """29 → h → h → 5 with the chosen activation after each hidden layer."""

    def __init__(self, hparams: DenseParams) -> None:
        super().__init__(hparams)
        h = hparams.hidden
        act = ACTIVATIONS[hparams.activation]
        self.layers = nn.Sequential(nn.Linear(ONE_HOT_DIM, h), act(), nn.Linear(h, h), act(), nn.Linear(h, NUM_ACTIONS))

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
        self.vqc = VQC(q, hparams.n_layers, hparams.quantum_backend, hparams.scaling_init)
        self.post = _dense_head(q, h, hparams.activation)

    def forward(self, x: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Q-values (B, 5); ``generator`` is unused (the network is deterministic)."""
        return self.post(self.vqc(self.pre(check_states(x))))


def spiking_neurons(hparams: SpikingParams) -> nn.Module:
    """One layer's neurons of the model ``hparams.neuron``, with the config's time constants."""
    if hparams.neuron == "exact":
        return snn.Synaptic(alpha=hparams.alpha, beta=hparams.beta, threshold=THRESHOLD, spike_grad=fast_sigmoid_spike)
    return NorseLIF(hparams.tau_mem, hparams.tau_syn, hparams.norse_reset)


def spiking_gain(hparams: SpikingParams) -> float:
    """The mean membrane under a constant unit current, no reset, of ``hparams.neuron`` over T steps."""
    if hparams.neuron == "exact":
        return synaptic_gain(hparams.alpha, hparams.beta, hparams.num_steps)
    return norse_gain(hparams.tau_mem, hparams.tau_syn, hparams.num_steps)


def max_over_steps(spikes: torch.Tensor) -> torch.Tensor:
    """The running maximum of spikes (T, B, n) over T from 0, as the authors' readout folds it step by
    step with ``torch.max``, whose gradient a tie splits in halves between its two sides."""
    result = torch.zeros_like(spikes[0])
    for step in spikes:
        result = torch.maximum(result, step)
    return result


class SpikingStack(nn.Module):
    """Linear + LIF layers on input spikes (T, B, width_0); returns each layer's spike rate over T
    (the last layer's maximum over T instead with ``readout: max``)."""

    def __init__(self, widths: Sequence[int], hparams: SpikingParams) -> None:
        super().__init__()
        self.hparams = hparams
        self.linears = nn.ModuleList(nn.Linear(a, b) for a, b in pairwise(widths))
        self.neurons = nn.ModuleList(spiking_neurons(hparams) for _ in self.linears)
        if hparams.init == "firing":
            gain = spiking_gain(hparams)
            rates = one_hot_input_rates(hparams.spike_probability)
            for linear in self.linears:
                init_spiking_linear(linear, rates, gain)
                rates = torch.full((linear.out_features,), HIDDEN_RATES[hparams.neuron])

    def forward(self, spikes: torch.Tensor) -> list[torch.Tensor]:
        """Mean firing rate per neuron (B, n) of each spiking layer, for input spikes (T, B, width_0);
        with ``readout: max`` the last entry is the last layer's maximum over T."""
        rates = []
        for linear, neuron in zip(self.linears, self.neurons, strict=True):
            current = linear(spikes)  # one matmul for all T steps
            spikes = run_synaptic(neuron, current) if self.hparams.neuron == "exact" else neuron(current)
            rates.append(spikes.mean(dim=0))
        if self.hparams.readout == "max":
            rates[-1] = max_over_steps(spikes)
        return rates


class SpikingNetwork(QNetwork):
    """Base of the spiking networks: they need a generator and expose their input spikes and rates."""

    is_spiking: ClassVar[bool] = True
    stack: SpikingStack

    def encode(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Poisson input spikes (T, B, 29) of 0.0/1.0 in x's dtype for states x (B, 29), from ``generator``."""
        check_generator(generator, f"the {self.agent} network")
        hp = self.hparams
        return poisson_encode(check_states(x), hp.f_max, hp.dt, hp.num_steps, generator)

    def check_spikes(self, spikes: torch.Tensor) -> torch.Tensor:
        """Input spikes (T, B, 29) (floating, bool or uint8) in the first Linear's dtype, else ValueError."""
        steps = self.hparams.num_steps
        is_tensor = isinstance(spikes, torch.Tensor)
        if not is_tensor or spikes.ndim != 3 or (spikes.shape[0], spikes.shape[2]) != (steps, ONE_HOT_DIM):
            shape = tuple(spikes.shape) if is_tensor else type(spikes).__name__
            raise ValueError(f"input spikes must be a tensor of shape ({steps}, batch, {ONE_HOT_DIM}), got {shape}")
        return spikes.to(self.stack.linears[0].weight.dtype)

    def spike_rates(self, x: torch.Tensor, generator: torch.Generator) -> list[torch.Tensor]:
        """Mean firing rate per neuron (B, n) of each spiking layer, in order (the last: the readout's input)."""
        return self.stack(self.encode(x, generator))

    def readout(self, rates: torch.Tensor) -> torch.Tensor:
        """Q-values from the last spiking layer's rates."""
        raise NotImplementedError

    def forward_spikes(self, spikes: torch.Tensor) -> torch.Tensor:
        """Q-values (B, 5) for given input spikes (T, B, 29), e.g. stored ones from :meth:`encode`."""
        return self.readout(self.stack(self.check_spikes(spikes))[-1])

    def forward(self, x: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Q-values (B, 5) for one Poisson realisation drawn from ``generator``."""
        return self.forward_spikes(self.encode(x, generator))


class SNN(SpikingNetwork):
    """Poisson encoder; Linear 29 → h + LIF; Linear h → h + LIF; mean (or max) over T; Linear h → 5."""

    def __init__(self, hparams: SpikingParams) -> None:
        super().__init__(hparams)
        h = hparams.hidden
        self.stack = SpikingStack((ONE_HOT_DIM, h, h), hparams)
        self.head = nn.Linear(h, NUM_ACTIONS)

    def readout(self, rates: torch.Tensor) -> torch.Tensor:
        """Linear h → 5 on the rates."""
        return self.head(rates)


class QSNN(SpikingNetwork):
    """Poisson encoder; Linear 29 → h + LIF; Linear h → q + LIF; mean (or max) over T; VQC; Linear q → h, ReLU, → 5."""

    def __init__(self, hparams: QuantumSpikingParams) -> None:
        super().__init__(hparams)
        h, q = hparams.hidden, hparams.n_qubits
        self.stack = SpikingStack((ONE_HOT_DIM, h, q), hparams)
        self.vqc = VQC(q, hparams.n_layers, hparams.quantum_backend, hparams.scaling_init)
        self.post = _dense_head(q, h, "relu")

    def readout(self, rates: torch.Tensor) -> torch.Tensor:
        """The VQC on the rates r ∈ [0, 1]^q, then the classical head."""
        return self.head(self.vqc(rates))

    def circuit_inputs(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """The VQC's inputs (B, q): the last spiking layer's readout, for one Poisson realisation."""
        return self.spike_rates(x, generator)[-1]

    def head(self, expvals: torch.Tensor) -> torch.Tensor:
        """Q-values (B, 5) from the VQC's outputs ⟨Z_i⟩ (B, q): the classical layers after the circuit.

        Split out so that the hardware run (paper §IV-D) can feed it ⟨Z_i⟩ measured on a backend.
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
    counts = {"qtable": NUM_STATES * NUM_ACTIONS}
    with torch.random.fork_rng(devices=[]):  # building draws weights: leave the caller's RNG alone
        for agent in NETWORK_AGENTS:
            counts[agent] = count_parameters(build_network(agent, {}))
    return counts
