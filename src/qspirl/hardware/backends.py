"""The backends (``hardware.backend``): opening one, transpiling the VQC for it, and its local noise.

- ``fake_fez`` (or any other fake device of qiskit-ibm-runtime's fake provider, e.g. ``fake_torino``,
  checked by :func:`qspirl.hardware.backend_names.check_backend`): qiskit-ibm-runtime's ``FakeFez``, simulated
  locally by Aer with its noise model restricted to the physical qubits the transpiled circuit
  uses. Why: with the full 156-qubit model every job spent 30-40 s passing the model to Aer, and
  building it takes ~20 s; the restricted one is built in under a second and equals the full one
  on the kept qubits (tests/unit/hardware/test_hardware.py checks that on a small fake device). The default
  transpiler settings put the 8 logical qubits on 8 physical ones (no routing ancillas), so Aer
  evolves an 8-qubit density matrix, at any shot count (see :func:`local_simulator`); with routing
  ancillas (e.g. optimization level 2 or 3, which route through 12 qubits) a step takes ~20 s
  instead of ~1 s.
- ``aer``: a noiseless ``AerSimulator``, shot noise only (for tests).
- ``none``: nothing runs; the outputs say the run was skipped.
- ``ibm_<name>``: that IBM Quantum backend, through ``QiskitRuntimeService`` with the token and
  instance from ``QISKIT_IBM_TOKEN`` and ``QISKIT_IBM_INSTANCE``, the steps batched in a ``Session``.
"""

from __future__ import annotations

from . import qiskit_extra  # noqa: F401  (first: names the extra to install when Qiskit is missing)

# isort: split

import contextlib
import importlib
import os
import warnings
from collections.abc import Iterable, Iterator
from typing import Any

from qiskit import QuantumCircuit
from qiskit.converters import circuit_to_dag
from qiskit.providers import BackendV2
from qiskit.transpiler import generate_preset_pass_manager
from qiskit_aer import AerSimulator
from qiskit_aer.noise import NoiseModel
from qiskit_aer.noise.device import basic_device_gate_errors, basic_device_readout_errors
from qiskit_ibm_runtime import QiskitRuntimeService, Session
from qiskit_ibm_runtime.fake_provider.fake_backend import FakeBackendV2
from qiskit_ibm_runtime.models import BackendProperties

from ..constants import NOISELESS_BACKEND
from ..errors import ConfigError
from .backend_names import INSTANCE_VAR, TOKEN_VAR, check_credentials
from .config import HardwareConfig

#: Most active qubits for which a fake device is simulated as a density matrix (see local_simulator).
DENSITY_MATRIX_MAX_QUBITS: int = 10


def open_backend(config: HardwareConfig) -> BackendV2:
    """The backend the circuits are transpiled for; an IBM one needs the token in the environment."""
    if config.skipped:
        raise ConfigError("hardware.backend is none: there is no backend to open (the run is skipped)")
    if config.backend == NOISELESS_BACKEND:
        return AerSimulator()
    if config.local:
        return fake_backend(config.backend)
    check_credentials(config.backend)
    token = os.environ[TOKEN_VAR]
    service = QiskitRuntimeService(channel=config.channel, token=token, instance=os.environ.get(INSTANCE_VAR))
    return service.backend(config.backend)


def fake_backend(name: str) -> FakeBackendV2:
    """The fake device ``name`` (``fake_<device>``) of qiskit-ibm-runtime's fake provider, from its own module."""
    module = importlib.import_module(f"qiskit_ibm_runtime.fake_provider.backends.{name.removeprefix('fake_')}")
    for value in vars(module).values():
        if isinstance(value, type) and issubclass(value, FakeBackendV2) and value.backend_name == name:
            return value()
    raise ConfigError(f"hardware.backend={name!r}: qiskit-ibm-runtime's fake provider has no such device")


def transpile_vqc(circuit: QuantumCircuit, backend: BackendV2, config: HardwareConfig) -> QuantumCircuit:
    """The ISA circuit for ``backend`` by the preset pass manager, reproducible by ``seed_transpiler``."""
    layout = None if config.initial_layout is None else list(config.initial_layout)
    manager = generate_preset_pass_manager(
        optimization_level=config.optimization_level,
        backend=backend,
        seed_transpiler=config.seed_transpiler,
        initial_layout=layout,
    )
    return manager.run(circuit)


def active_qubits(circuit: QuantumCircuit) -> list[int]:
    """Indices of the (physical) qubits that some instruction of ``circuit`` acts on, sorted."""
    idle = set(circuit_to_dag(circuit).idle_wires())
    return sorted(circuit.find_bit(qubit).index for qubit in circuit.qubits if qubit not in idle)


def layout_of(circuit: QuantumCircuit, n_qubits: int) -> dict[str, list[int]]:
    """Physical qubit of each logical one at the start and at the end, and every qubit used."""
    if circuit.layout is None:
        initial = final = list(range(n_qubits))
    else:
        initial = list(circuit.layout.initial_index_layout(filter_ancillas=True))
        final = list(circuit.layout.final_index_layout(filter_ancillas=True))
    return {"initial": initial, "final": final, "physical_qubits": active_qubits(circuit)}


def two_qubit_gate_count(circuit: QuantumCircuit) -> int:
    """Number of two-qubit operations in ``circuit``."""
    return sum(1 for instruction in circuit.data if instruction.operation.num_qubits == 2)


def device_noise_model(backend: FakeBackendV2, qubits: Iterable[int]) -> NoiseModel:
    """The fake device's noise model (as ``FakeBackendV2`` builds it) on the gates within ``qubits`` only.

    Readout errors, and depolarising plus thermal-relaxation gate errors, from the device properties
    at temperature 0. The fake backend's delay-relaxation pass is left out: the preset pass manager
    schedules nothing here, so the circuits hold no delays.
    """
    keep = set(qubits)
    raw = backend.properties().to_dict()
    raw["gates"] = [gate for gate in raw["gates"] if set(gate["qubits"]) <= keep]
    properties = BackendProperties.from_dict(raw)
    model = NoiseModel(basis_gates=backend.configuration().basis_gates)
    for gate_qubits, error in basic_device_readout_errors(properties):
        if set(gate_qubits) <= keep:
            model.add_readout_error(error, gate_qubits)
    with warnings.catch_warnings():  # T2 > 2·T1 truncation notices, silenced as FakeBackendV2 does
        warnings.filterwarnings("ignore", module="qiskit_aer.noise.device.models")
        for name, gate_qubits, error in basic_device_gate_errors(properties, temperature=0):
            model.add_quantum_error(error, name, gate_qubits)
    return model


def local_simulator(backend: BackendV2, qubits: Iterable[int], threads: int = 1) -> AerSimulator:
    """The Aer simulator that runs the circuits locally: the fake device's noise on ``qubits``, or none.

    A fake device on at most :data:`DENSITY_MATRIX_MAX_QUBITS` qubits is simulated as a density
    matrix, whose cost does not depend on the shots (~0.09 s a circuit on 8 qubits). Aer's automatic
    choice would take noisy statevector trajectories whenever shots ≤ 2^qubits, one per shot
    (~0.6 s a circuit at 256 shots on 8 qubits). ``threads`` run whole circuits of a job side by
    side: splitting one 8-qubit density matrix's updates over two threads was ~2.5× slower than one.
    """
    qubits = list(qubits)
    parallel = {"max_parallel_threads": threads, "max_parallel_experiments": threads}
    if isinstance(backend, FakeBackendV2):
        method = "density_matrix" if len(qubits) <= DENSITY_MATRIX_MAX_QUBITS else "automatic"
        return AerSimulator(method=method, noise_model=device_noise_model(backend, qubits), **parallel)
    if isinstance(backend, AerSimulator):
        return AerSimulator(**parallel)
    raise ConfigError(
        f"{backend.name} is not simulated locally; choose a fake device (e.g. fake_fez) or {NOISELESS_BACKEND}"
    )


@contextlib.contextmanager
def execution_mode(
    backend: BackendV2, qubits: Iterable[int], config: HardwareConfig, threads: int = 1
) -> Iterator[Any]:
    """What the Estimator runs on: a local simulator, an IBM ``Session`` (closed afterwards), or the backend."""
    if config.local:
        yield local_simulator(backend, qubits, threads)
    elif config.session:
        with Session(backend=backend) as session:
            yield session
    else:
        yield backend
