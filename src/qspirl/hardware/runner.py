"""Running the VQC on a backend: the Estimator runner, and the two set-ups both runs share.

Every run (the episode, the noisy evaluation) first opens its backend and checks that the exact
branch is the Q-table (:func:`set_up`), then transpiles the VQC and runs it through an Estimator
(:func:`circuit_runner`). Each submitted job's id is logged as soon as it is submitted.

Circuits run through qiskit-ibm-runtime's ``EstimatorV2`` (deprecated in 0.50 in favour of the
client-side ``executor_estimator.Estimator``, whose defaults add twirling and readout mitigation;
the legacy one gives raw estimates at ``resilience_level`` 0 and runs locally on Aer unchanged).
"""

from __future__ import annotations

from . import qiskit_extra  # noqa: F401  (first: names the extra to install when Qiskit is missing)

# isort: split

import contextlib
import logging
import math
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from qiskit import QuantumCircuit
from qiskit.providers import BackendV2
from qiskit_ibm_runtime import EstimatorV2

from ..agents.networks import QSNN, QNetwork
from ..agents.vqc import QiskitVQC, qiskit_circuit, z_observables
from .backends import execution_mode, layout_of, open_backend, transpile_vqc, two_qubit_gate_count
from .config import HardwareConfig
from .exact import check_matches_table, check_qsnn, circuit_inputs, exact_outputs, network_angles

log = logging.getLogger(__name__)


def precision_for(shots: int) -> float:
    """The Estimator precision that makes Qiskit's local rule ``ceil(1 / precision²)`` give ``shots``."""
    precision = 1.0 / math.sqrt(shots)
    while math.ceil(1.0 / precision**2) > shots:
        precision = math.nextafter(precision, 1.0)
    return precision


def shot_seed(seed: int, step: int) -> int:
    """Simulator seed of one step: distinct per step, never 0 (local mode ignores a seed of 0)."""
    return int(np.random.SeedSequence([seed, step]).generate_state(1, np.uint32)[0]) + 1


class CircuitRunner:
    """⟨Z_i⟩ of the transpiled VQC, one Estimator job per call: for one input, or for a batch in one PUB."""

    def __init__(
        self,
        vqc: QiskitVQC,
        isa: QuantumCircuit,
        angles: tuple[np.ndarray, np.ndarray],
        mode: Any,
        config: HardwareConfig,
    ) -> None:
        self.vqc, self.isa, self.angles, self.config = vqc, isa, angles, config
        n_qubits = vqc.circuit.num_qubits
        self.observables = [obs.apply_layout(isa.layout) for obs in z_observables(n_qubits)]
        with warnings.catch_warnings():  # the deprecation of EstimatorV2 (see the module docstring)
            warnings.filterwarnings("ignore", category=DeprecationWarning, message=".*EstimatorV2.*")
            self.estimator = EstimatorV2(mode=mode)
        if not config.local:
            self.estimator.options.default_shots = config.shots
            self.estimator.options.resilience_level = config.resilience_level

    def expval(self, x: np.ndarray, step: int) -> tuple[np.ndarray, str, int]:
        """Measured ⟨Z_i⟩ (q,), the job id and the shots it took, for circuit input x (q,)."""
        values = self.vqc.parameter_values(x, *self.angles)
        evs, job_id, shots = self._run(values, shot_seed(self.config.seed, step), f"step {step}")
        return evs.reshape(-1), job_id, shots

    def expvals(self, xs: np.ndarray, seed: int, label: str = "batch") -> tuple[np.ndarray, str, int]:
        """Measured ⟨Z_i⟩ (n, q) for inputs xs (n, q): one job, one PUB of n parameter sets × q observables."""
        values = self.vqc.parameter_values(np.atleast_2d(xs), *self.angles)[:, None, :]  # broadcasts to (n, q)
        return self._run(values, seed, label)

    def _run(self, values: np.ndarray, seed: int, label: str) -> tuple[np.ndarray, str, int]:
        """Run one PUB of parameter ``values``; ``seed`` seeds a local simulator (IBM backends ignore it)."""
        if self.config.local:
            self.estimator.options.simulator.seed_simulator = seed
            pub = (self.isa, self.observables, values, precision_for(self.config.shots))
        else:
            pub = (self.isa, self.observables, values)
        job = self.estimator.run([pub])
        job_id = str(job.job_id())
        log.info("%s: job %s submitted", label, job_id)
        result = job.result()[0]
        shots = int(result.metadata.get("shots", self.config.shots))
        return np.asarray(result.data.evs, dtype=float), job_id, shots


def circuit_metrics(isa: QuantumCircuit, layout: Mapping[str, list[int]]) -> dict[str, Any]:
    """Depth, two-qubit gate count, gate counts and layout of the transpiled circuit."""
    return {
        "transpiled_depth": int(isa.depth()),
        "two_qubit_gates": two_qubit_gate_count(isa),
        "count_ops": {name: int(count) for name, count in isa.count_ops().items()},
        "layout": dict(layout),
    }


@dataclass(frozen=True)
class Setup:
    """What a run starts from: the opened backend, the QSNN, and its exact branch on every state."""

    backend: BackendV2
    network: QSNN
    rates: np.ndarray  # (2560, q) float64: every state's circuit inputs
    z_exact: np.ndarray  # (2560, q)
    q_exact: np.ndarray  # (2560, 5): the Q-table's rows, recomputed


def set_up(network: QNetwork, table: np.ndarray, config: HardwareConfig, encoding_seed: int) -> Setup:
    """Open the backend, then check the QSNN, draw its circuit inputs and check its exact branch against ``table``.

    The backend comes first, so that missing credentials fail before any work.
    """
    backend = open_backend(config)
    network = check_qsnn(network)
    rates = circuit_inputs(network, encoding_seed)
    z_exact, q_exact = exact_outputs(network, rates)
    check_matches_table(q_exact, table)
    log.info(
        "%s opened as %s; the exact branch (encoding seed %d) is the Q-table",
        config.backend,
        backend.name,
        encoding_seed,
    )
    return Setup(backend, network, rates.double().numpy(), z_exact, q_exact)


def transpiled_vqc(
    n_qubits: int, n_layers: int, backend: BackendV2, config: HardwareConfig
) -> tuple[QiskitVQC, QuantumCircuit, dict[str, Any]]:
    """The VQC of ``n_qubits`` × ``n_layers``, its ISA circuit for ``backend`` and its :func:`circuit_metrics`."""
    vqc = qiskit_circuit(n_qubits, n_layers)
    isa = transpile_vqc(vqc.circuit, backend, config)
    return vqc, isa, circuit_metrics(isa, layout_of(isa, n_qubits))


@contextlib.contextmanager
def circuit_runner(
    network: QSNN, backend: BackendV2, config: HardwareConfig, threads: int = 1
) -> Iterator[tuple[CircuitRunner, dict[str, Any]]]:
    """The VQC of ``network`` transpiled for ``backend``, ready to run, and its :func:`circuit_metrics`.

    The execution mode (a local simulator, an IBM ``Session``) is closed when the block ends.
    """
    vqc, isa, metrics = transpiled_vqc(network.hparams.n_qubits, network.hparams.n_layers, backend, config)
    layout = metrics["layout"]
    log.info(
        "VQC transpiled for %s: depth %d, %d two-qubit gates, physical qubits %s",
        backend.name,
        metrics["transpiled_depth"],
        metrics["two_qubit_gates"],
        layout["physical_qubits"],
    )
    with execution_mode(backend, layout["physical_qubits"], config, threads) as mode:
        yield CircuitRunner(vqc, isa, network_angles(network), mode, config), metrics
