"""The agents' hyperparameters (paper §III-B and Table hyperparams): one frozen dataclass per agent,
validated on construction, and :func:`build_params`, which turns a config mapping into one.

Light on purpose (no torch): validating a configuration while the workflow is planned builds
every candidate's hyperparameters, and only the networks (:mod:`qspirl.agents.networks`) need torch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar

from ..constants import AGENTS, N_LAYERS, N_QUBITS, VQC_BACKENDS
from ..errors import ConfigError, reject_unknown_keys

#: The agents with a Q-network (all but the table).
NETWORK_AGENTS: tuple[str, ...] = ("mlp", "snn", "qmlp", "qsnn")
#: Hidden activations of the dense networks (the grid of paper Table hyperparams).
ACTIVATION_NAMES: tuple[str, ...] = ("relu", "tanh", "sigmoid")
#: Spiking neuron models (see :mod:`qspirl.agents.spiking`): the authors' Norse LIF, or snnTorch's Synaptic.
NEURONS: tuple[str, ...] = ("norse", "exact")
#: Initialisations of the spiking layers' Linears: rescaled to fire, or PyTorch's default.
INITS: tuple[str, ...] = ("firing", "torch")
#: The ``norse`` neuron's reset: passing the surrogate gradient (Norse's ``LIFCell``) or detached.
NORSE_RESETS: tuple[str, ...] = ("graph", "detached")
#: How the last spiking layer's spikes become the readout's input: their mean over T (the paper's
#: text) or their maximum over T (the authors' code).
READOUTS: tuple[str, ...] = ("mean", "max")
#: Initial VQC ``scaling``: uniform in [0, 2π) like ``weights`` (PennyLane TorchLayer's draw), or 1.
SCALING_INITS: tuple[str, ...] = ("uniform", "ones")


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
        _check_choice(self, "activation", ACTIVATION_NAMES)
        _check_int(self, "hidden", 1)


@dataclass(frozen=True, kw_only=True)
class SpikingParams(TableParams):
    """SNN hyperparameters: Poisson f_max (Hz), T steps of Δt (s), time constants τ_mem, τ_syn (s),
    width, the neuron model (one of :data:`NEURONS`) with the ``norse`` one's reset (one of
    :data:`NORSE_RESETS`), the spiking layers' init (one of :data:`INITS`) and the readout over T
    (one of :data:`READOUTS`)."""

    agent: ClassVar[str] = "snn"
    f_max: float = 100.0
    num_steps: int = 10
    dt: float = 0.2
    tau_mem: float = 0.02
    tau_syn: float = 0.01
    hidden: int = 30
    neuron: str = "norse"
    norse_reset: str = "graph"
    init: str = "torch"
    readout: str = "mean"

    def __post_init__(self) -> None:
        """Validate every field; numbers are stored as floats."""
        for name in ("f_max", "dt", "tau_mem", "tau_syn"):
            _check_positive(self, name)
        _check_int(self, "num_steps", 1)
        _check_int(self, "hidden", 1)
        _check_choice(self, "neuron", NEURONS)
        _check_choice(self, "norse_reset", NORSE_RESETS)
        if self.neuron != "norse" and self.norse_reset != "graph":
            raise _invalid(self, "norse_reset", f"it applies to neuron norse only, not {self.neuron}; leave it out")
        _check_choice(self, "init", INITS)
        _check_choice(self, "readout", READOUTS)

    @property
    def alpha(self) -> float:
        """Synaptic decay per step of the ``exact`` neuron, exp(−Δt/τ_syn): the solution of dI/dt = −I/τ_syn."""
        return math.exp(-self.dt / self.tau_syn)

    @property
    def beta(self) -> float:
        """Membrane decay per step of the ``exact`` neuron, exp(−Δt/τ_mem): the solution of dU/dt = −U/τ_mem."""
        return math.exp(-self.dt / self.tau_mem)

    @property
    def spike_probability(self) -> float:
        """Per-step spike probability of an active input channel (x_j = 1), as the encoder computes it.

        Only the networks ask for it (their initialisation), so torch is imported here, not above.
        """
        import torch

        from .encoding import spike_probability

        return float(spike_probability(torch.tensor(1.0, dtype=torch.float64), self.f_max, self.dt))


@dataclass(frozen=True, kw_only=True)
class QuantumMixin:
    """The VQC's settings (paper: q = 8 qubits, L = 3 layers), its simulator backend and the initial
    ``scaling`` (one of :data:`SCALING_INITS`)."""

    quantum_backend: str = "torch"
    n_qubits: int = N_QUBITS
    n_layers: int = N_LAYERS
    scaling_init: str = "uniform"

    def check_quantum(self) -> None:
        """Validate the VQC fields."""
        _check_choice(self, "quantum_backend", VQC_BACKENDS)
        _check_choice(self, "scaling_init", SCALING_INITS)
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
    reject_unknown_keys(f"hparams of {agent}:", hparams, [field.name for field in fields(cls)])
    return cls(**hparams)
