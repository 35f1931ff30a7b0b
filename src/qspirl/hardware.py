"""The hardware run (paper §IV-E): one test episode of a QSNN with its VQC on a Qiskit backend.

The classical layers run on the CPU; at every step the circuit runs on the backend (1024 shots by
default) and the action is the argmax of the Q-values computed from the measured ⟨Z_i⟩, online.
The spiking part is not re-sampled: the circuit inputs of all 2560 states are drawn once, from the
Q-table's encoding seed and in its order (as :func:`qspirl.qtable.table_from_network` does), so the
exact branch recorded beside the backend's reproduces the Q-table's rows and every difference
between the two branches is the backend's (shot noise, device noise).

Backends (``hardware.backend``):

- ``fake_fez`` (or any other fake device of qiskit-ibm-runtime's fake provider, e.g. ``fake_torino``,
  checked by :func:`qspirl.config.check_backend`): qiskit-ibm-runtime's ``FakeFez``, simulated
  locally by Aer with its noise model restricted to the physical qubits the transpiled circuit
  uses. Why: with the full 156-qubit model every job spent 30-40 s passing the model to Aer, and
  building it takes ~20 s; the restricted one is built in under a second and equals the full one
  on the kept qubits (tests/test_hardware.py checks that on a small fake device). The default
  transpiler settings put the 8 logical qubits on 8 physical ones (no routing ancillas), so Aer
  evolves an 8-qubit density matrix, at any shot count (see :func:`local_simulator`); with routing
  ancillas (e.g. optimization level 2 or 3, which route through 12 qubits) a step takes ~20 s
  instead of ~1 s.
- ``aer``: a noiseless ``AerSimulator``, shot noise only (for tests).
- ``none``: nothing runs; the outputs say the run was skipped.
- ``ibm_<name>``: that IBM Quantum backend, through ``QiskitRuntimeService`` with the token and
  instance from ``QISKIT_IBM_TOKEN`` and ``QISKIT_IBM_INSTANCE``, the steps batched in a ``Session``.

The noisy evaluation (``hardware.noisy_eval``) asks what the one episode cannot: how the backend's
noise moves SR, SPL, PL and TR over all test seeds. The greedy policy only ever reads the 2560-state
Q-table, so the 2560 circuits (one per state, the state's fixed rates as inputs) run once per
condition, batched: one PUB of 256 parameter sets per job on a local simulator (ten jobs), a
single job on an IBM backend. The conditions: shot noise alone (noiseless Aer) and the configured
backend (device noise plus shot noise). Each state's measured ⟨Z⟩ goes through the classical head into a
noisy Q-table, and that table is played on the test seeds like the exact one. That is one noisy
draw per state frozen into a table, not fresh noise at every visit as the online episode has.

Circuits run through qiskit-ibm-runtime's ``EstimatorV2`` (deprecated in 0.50 in favour of the
client-side ``executor_estimator.Estimator``, whose defaults add twirling and readout mitigation;
the legacy one gives raw estimates at ``resilience_level`` 0 and runs locally on Aer unchanged).
"""

from __future__ import annotations

import contextlib
import importlib
import json
import math
import os
import time
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from matplotlib.figure import Figure
from qiskit import QuantumCircuit
from qiskit.converters import circuit_to_dag
from qiskit.providers import BackendV2
from qiskit.transpiler import generate_preset_pass_manager
from qiskit_aer import AerSimulator
from qiskit_aer.noise import NoiseModel
from qiskit_aer.noise.device import basic_device_gate_errors, basic_device_readout_errors
from qiskit_ibm_runtime import EstimatorV2, QiskitRuntimeService, Session
from qiskit_ibm_runtime.fake_provider.fake_backend import FakeBackendV2
from qiskit_ibm_runtime.models import BackendProperties

from . import state as state_codec
from .artefacts import atomic_path, read_json, write_atomic, write_json, write_parquet
from .config import (
    INSTANCE_VAR,
    NOISELESS_BACKEND,
    TOKEN_VAR,
    check_backend,
    check_credentials,
    is_local_backend,
    noisy_eval_enabled,
)
from .env import EnvConfig, GridNavEnv
from .errors import ArtefactError, ConfigError
from .evaluate import evaluate_policy, masked_argmax, run_episode
from .figures import draw_trajectory, save_figure
from .metrics import summarize
from .models import QSNN, QNetwork
from .qtable import greedy_policy, load_model, load_qtable, network_from_payload
from .report import METRICS, MISSING, format_mean_se, format_number
from .select import run_id
from .vqc import QiskitVQC, qiskit_circuit, z_observables

SKIP: str = "none"
NOISELESS: str = NOISELESS_BACKEND
CHANNELS: tuple[str, ...] = ("ibm_quantum_platform", "ibm_cloud")
#: Most active qubits for which a fake device is simulated as a density matrix (see local_simulator).
DENSITY_MATRIX_MAX_QUBITS: int = 10
#: States per batched job on a local simulator: a job holds all its bound circuits at once, ~2 MB
#: each on FakeFez's 156 qubits, so the 2560 in one job would take ~5 GB. IBM backends take one job.
LOCAL_JOB_STATES: int = 256
#: Columns of ``results/hardware/episode.parquet``, one row per step.
STEP_COLUMNS: tuple[str, ...] = (
    "step", "state_index", "rates", "z_backend", "z_exact", "q_backend", "q_exact",
    "action_backend", "action_exact", "agree", "job_id", "shots", "seconds",
)  # fmt: skip


# ----------------------------------------------------------------------------------------------
# Configuration
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HardwareConfig:
    """The ``hardware`` section of the pipeline config; missing keys take these defaults."""

    backend: str = "fake_fez"
    shots: int = 1024
    seed: int = 2000
    max_steps: int | None = None
    optimization_level: int = 1
    seed_transpiler: int = 1
    initial_layout: tuple[int, ...] | None = None
    channel: str = "ibm_quantum_platform"
    session: bool = True
    resilience_level: int = 0
    noisy_eval: bool | None = None

    def __post_init__(self) -> None:
        """Validate the fields that the schema cannot relate to each other, and the backend's name."""
        check_backend(self.backend)
        if self.shots < 1 or (self.max_steps is not None and self.max_steps < 1):
            raise ConfigError(f"hardware.shots={self.shots} and hardware.max_steps={self.max_steps} must be ≥ 1")
        if self.optimization_level not in (0, 1, 2, 3):
            raise ConfigError(f"hardware.optimization_level={self.optimization_level} must be 0, 1, 2 or 3")
        if self.channel not in CHANNELS:
            raise ConfigError(f"hardware.channel={self.channel!r} must be one of {', '.join(CHANNELS)}")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> HardwareConfig:
        """Build from the config mapping; an unknown key is a ConfigError naming the allowed ones."""
        allowed = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(allowed))
        if unknown:
            raise ConfigError(f"hardware has unknown key(s) {unknown}; allowed: {', '.join(allowed)}")
        values = dict(values)
        if values.get("initial_layout") is not None:
            values["initial_layout"] = tuple(int(q) for q in values["initial_layout"])
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """Plain values, for JSON."""
        values = asdict(self)
        values["initial_layout"] = None if self.initial_layout is None else list(self.initial_layout)
        return values

    @property
    def skipped(self) -> bool:
        """True when the config asks for no hardware run."""
        return self.backend == SKIP

    @property
    def local(self) -> bool:
        """True when the circuits are simulated on this machine (no account needed)."""
        return is_local_backend(self.backend)

    @property
    def runs_noisy_eval(self) -> bool:
        """True when the noisy Q-table evaluation runs: ``noisy_eval``, or if null, on local backends only."""
        return noisy_eval_enabled(self.to_dict())


# ----------------------------------------------------------------------------------------------
# The classical parts and the exact branch
# ----------------------------------------------------------------------------------------------


def check_qsnn(network: QNetwork) -> QSNN:
    """Return the network if it is a QSNN, else an ArtefactError naming what was given."""
    if not isinstance(network, QSNN):
        raise ArtefactError(f"the hardware run needs a trained QSNN, got a {network.agent} model")
    return network


@dataclass(frozen=True)
class SelectedModel:
    """The selected run's model file, its rebuilt network, and the Q-table converted from it."""

    model: str
    network: QNetwork
    table: np.ndarray
    encoding_seed: int


def load_selected(runs: Iterable[tuple[str, int]], models: Iterable[str], selection: str, table: str) -> SelectedModel:
    """Pick the winner of ``selection`` among the candidate ``runs`` (aligned with ``models``) and load it."""
    by_run = {run_id(cid, seed): path for (cid, seed), path in zip(runs, models, strict=True)}
    model = by_run[read_json(selection)["winner"]]
    q, meta = load_qtable(table)
    return SelectedModel(model, network_from_payload(load_model(model)), q, meta["encoding_seed"])


def circuit_inputs(network: QSNN, encoding_seed: int) -> torch.Tensor:
    """The VQC inputs (2560, q) of every state: one Poisson realisation, drawn as the Q-table's."""
    generator = torch.Generator().manual_seed(encoding_seed)
    states = torch.from_numpy(np.array(state_codec.one_hot_table()))
    with torch.no_grad():
        return network.circuit_inputs(states, generator)


def exact_outputs(network: QSNN, rates: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """⟨Z_i⟩ (2560, q) and Q (2560, 5) of the exact simulator for every state, as the Q-table computed them."""
    with torch.no_grad():
        expvals = network.vqc(rates)
        return expvals.double().numpy(), network.head(expvals).double().numpy()


def head_qs(network: QSNN, expvals: np.ndarray) -> np.ndarray:
    """Q-values (n, 5) of measured ⟨Z⟩ vectors (n, q), through the classical layers after the circuit."""
    dtype = next(network.parameters()).dtype
    with torch.no_grad():
        return network.head(torch.as_tensor(expvals, dtype=dtype)).double().numpy()


def head_q(network: QSNN, expvals: np.ndarray) -> np.ndarray:
    """Q-values (5,) of one measured ⟨Z⟩ vector (q,)."""
    return head_qs(network, np.asarray(expvals)[None])[0]


def check_matches_table(q_exact: np.ndarray, table: np.ndarray, tolerance: float = 1e-5) -> None:
    """The exact branch must be the Q-table's network (up to float32 rounding), else ArtefactError."""
    if q_exact.shape != table.shape or not np.allclose(q_exact, table, rtol=tolerance, atol=tolerance):
        worst = float(np.max(np.abs(q_exact - table))) if q_exact.shape == table.shape else math.nan
        raise ArtefactError(
            f"the model's exact Q-values differ from the Q-table (max |ΔQ| = {worst:.3g}); the model and "
            "the table do not belong together, or the encoding seed differs: rerun the qtable rule"
        )


def network_angles(network: QSNN) -> tuple[np.ndarray, np.ndarray]:
    """The trained VQC's ``scaling`` and ``weights`` as float64 arrays (L, q, 3)."""
    return (network.vqc.scaling.detach().double().numpy(), network.vqc.weights.detach().double().numpy())


# ----------------------------------------------------------------------------------------------
# Backends, transpilation, noise
# ----------------------------------------------------------------------------------------------


def open_backend(config: HardwareConfig) -> BackendV2:
    """The backend the circuits are transpiled for; an IBM one needs the token in the environment."""
    if config.skipped:
        raise ConfigError("hardware.backend is none: there is no backend to open (the run is skipped)")
    if config.backend == NOISELESS:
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
    raise ConfigError(f"{backend.name} is not simulated locally; choose a fake device (e.g. fake_fez) or {NOISELESS}")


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


def precision_for(shots: int) -> float:
    """The Estimator precision that makes Qiskit's local rule ``ceil(1 / precision²)`` give ``shots``."""
    precision = 1.0 / math.sqrt(shots)
    while math.ceil(1.0 / precision**2) > shots:
        precision = math.nextafter(precision, 1.0)
    return precision


def shot_seed(seed: int, step: int) -> int:
    """Simulator seed of one step: distinct per step, never 0 (local mode ignores a seed of 0)."""
    return int(np.random.SeedSequence([seed, step]).generate_state(1, np.uint32)[0]) + 1


# ----------------------------------------------------------------------------------------------
# Running the circuit and the episode
# ----------------------------------------------------------------------------------------------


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
        evs, job_id, shots = self._run(values, shot_seed(self.config.seed, step))
        return evs.reshape(-1), job_id, shots

    def expvals(self, xs: np.ndarray, seed: int) -> tuple[np.ndarray, str, int]:
        """Measured ⟨Z_i⟩ (n, q) for inputs xs (n, q): one job, one PUB of n parameter sets × q observables."""
        values = self.vqc.parameter_values(np.atleast_2d(xs), *self.angles)[:, None, :]  # broadcasts to (n, q)
        return self._run(values, seed)

    def _run(self, values: np.ndarray, seed: int) -> tuple[np.ndarray, str, int]:
        """Run one PUB of parameter ``values``; ``seed`` seeds a local simulator (IBM backends ignore it)."""
        if self.config.local:
            self.estimator.options.simulator.seed_simulator = seed
            pub = (self.isa, self.observables, values, precision_for(self.config.shots))
        else:
            pub = (self.isa, self.observables, values)
        job = self.estimator.run([pub])
        result = job.result()[0]
        shots = int(result.metadata.get("shots", self.config.shots))
        return np.asarray(result.data.evs, dtype=float), str(job.job_id()), shots


@dataclass
class HardwarePolicy:
    """The greedy online policy on backend ⟨Z⟩; records every step beside the exact branch."""

    network: QSNN
    rates: np.ndarray
    z_exact: np.ndarray
    q_exact: np.ndarray
    runner: CircuitRunner
    mask_invalid: bool = True
    rows: list[dict[str, Any]] = field(default_factory=list)

    def __call__(self, state_index: int, valid: list[bool]) -> int:
        """Run the circuit for this state's rates; return the greedy action of the resulting Q-values
        (over the valid actions when ``mask_invalid``, as the evaluation protocol)."""
        step = len(self.rows)
        start = time.perf_counter()
        z_backend, job_id, shots = self.runner.expval(self.rates[state_index], step)
        q_backend = head_q(self.network, z_backend)
        mask = valid if self.mask_invalid else [True] * len(valid)
        action, exact = masked_argmax(q_backend.tolist(), mask), masked_argmax(self.q_exact[state_index].tolist(), mask)
        self.rows.append({
            "step": step, "state_index": int(state_index), "rates": self.rates[state_index].tolist(),
            "z_backend": z_backend.tolist(), "z_exact": self.z_exact[state_index].tolist(),
            "q_backend": q_backend.tolist(), "q_exact": self.q_exact[state_index].tolist(),
            "action_backend": action, "action_exact": exact, "agree": action == exact,
            "job_id": job_id, "shots": shots, "seconds": time.perf_counter() - start,
        })  # fmt: skip
        return action

    def frame(self) -> pd.DataFrame:
        """The recorded steps, one row each, columns :data:`STEP_COLUMNS`."""
        return pd.DataFrame(self.rows, columns=list(STEP_COLUMNS))


@dataclass(frozen=True)
class HardwareRun:
    """What a hardware run produced: the episode row, the per-step frame, the metrics."""

    episode: dict[str, Any]
    steps: pd.DataFrame
    metrics: dict[str, Any]


def episode_env(env_config: EnvConfig, config: HardwareConfig) -> EnvConfig:
    """The test environment of the episode, with its step limit capped by ``hardware.max_steps``."""
    if config.max_steps is None:
        return env_config
    return env_config.with_(max_steps=min(env_config.max_steps, config.max_steps))


def run_hardware_episode(
    network: QNetwork,
    table: np.ndarray,
    env_config: EnvConfig,
    config: HardwareConfig,
    encoding_seed: int,
    threads: int = 1,
    mask_invalid: bool = True,
) -> HardwareRun:
    """Play test episode ``config.seed`` with the VQC on the backend; the exact branch beside it."""
    started = time.perf_counter()
    backend = open_backend(config)  # first, so missing credentials fail before any work
    network = check_qsnn(network)
    rates_t = circuit_inputs(network, encoding_seed)
    z_exact, q_exact = exact_outputs(network, rates_t)
    check_matches_table(q_exact, table)
    hp = network.hparams
    vqc = qiskit_circuit(hp.n_qubits, hp.n_layers)
    isa = transpile_vqc(vqc.circuit, backend, config)
    layout = layout_of(isa, hp.n_qubits)
    env = GridNavEnv(episode_env(env_config, config), training=False)
    with execution_mode(backend, layout["physical_qubits"], config, threads) as mode:
        runner = CircuitRunner(vqc, isa, network_angles(network), mode, config)
        policy = HardwarePolicy(network, rates_t.double().numpy(), z_exact, q_exact, runner, mask_invalid)
        setup = time.perf_counter() - started
        episode = run_episode(policy, env, config.seed)
    steps = policy.frame()
    metrics = episode_metrics(episode, steps, config, backend.name) | circuit_metrics(isa, layout)
    seconds = steps["seconds"]
    metrics["encoding_seed"] = encoding_seed
    metrics["seconds"] = {"setup": setup, "episode": float(seconds.sum()), "per_step": float(seconds.mean())}
    return HardwareRun(episode, steps, metrics)


def circuit_metrics(isa: QuantumCircuit, layout: Mapping[str, list[int]]) -> dict[str, Any]:
    """Depth, two-qubit gate count, gate counts and layout of the transpiled circuit."""
    return {
        "transpiled_depth": int(isa.depth()),
        "two_qubit_gates": two_qubit_gate_count(isa),
        "count_ops": {name: int(count) for name, count in isa.count_ops().items()},
        "layout": dict(layout),
    }


def episode_metrics(
    episode: Mapping[str, Any], steps: pd.DataFrame, config: HardwareConfig, backend_name: str
) -> dict[str, Any]:
    """SR, SPL, PL, TR of the episode, how it ran, and how often the backend agreed with the exact branch."""
    z_error = np.abs(np.stack(steps["z_backend"]) - np.stack(steps["z_exact"]))
    return {
        "skipped": False,
        "backend": config.backend,
        "backend_name": backend_name,
        "shots": config.shots,
        "seed": config.seed,
        "outcome": episode["outcome"],
        "steps": int(episode["steps"]),
        "sr": float(bool(episode["success"])),
        "spl": float(episode["spl"]),
        "pl": float(episode["path_length"]),
        "tr": float(episode["turn_rate"]),
        "shortest_path_length": float(episode["shortest_path_length"]),
        "action_agreement": float(steps["agree"].mean()),
        "n_disagreements": int((~steps["agree"]).sum()),
        "mean_abs_z_error": float(z_error.mean()),
        "job_ids": steps["job_id"].tolist(),
        "hardware": config.to_dict(),
    }


def skipped_run(config: HardwareConfig) -> HardwareRun:
    """The outputs of a run that ``hardware.backend: none`` skips: they say so."""
    reason = "hardware.backend is none; set it to fake_fez (local) or an IBM backend name to run"
    metrics = {"skipped": True, "reason": reason, "backend": config.backend, "hardware": config.to_dict()}
    return HardwareRun({}, pd.DataFrame(columns=list(STEP_COLUMNS)), metrics)


# ----------------------------------------------------------------------------------------------
# The noisy Q-table over the whole test set
# ----------------------------------------------------------------------------------------------

#: Conditions of the noisy evaluation, in table order: the Q-table itself, shot noise alone
#: (noiseless Aer), and the configured backend (its device noise plus shot noise).
NOISY_CONDITIONS: tuple[str, ...] = ("exact", "shot_noise", "device_noise")
#: How the LaTeX table names each condition.
NOISY_LABELS: dict[str, str] = {"exact": "Exact (Q-table)", "shot_noise": "Shot noise", "device_noise": "Device noise"}
#: Columns of ``results/tables/noisy_eval.parquet``, one row per condition. ``shots`` is 0 for the
#: exact ⟨Z⟩; ``n_states`` counts the states whose circuit ran (2560 in the pipeline) and
#: ``changed_actions`` is the share of them whose greedy action differs from the exact table's.
NOISY_COLUMNS: tuple[str, ...] = (
    "condition", "backend", "backend_name", "shots", "sr", "sr_se", "spl", "spl_se", "pl", "pl_se",
    "tr", "tr_se", "n_episodes", "n_success", "n_states", "changed_actions", "mean_abs_z_error",
    "job_ids", "seconds",
)  # fmt: skip
#: What the noisy evaluation did, in words, for its outputs' metadata.
NOISY_METHOD: str = (
    "per condition, the circuit of every state (its fixed spike rates from the encoding seed as inputs) ran "
    "once, in batched Estimator jobs (one PUB of many states each); the measured <Z> went through the "
    "classical head into a noisy Q-table, which was played greedily on the test seeds: one noisy draw per "
    "state frozen into a table, not fresh noise at every visit"
)
#: The ``backend`` of the exact condition: the Q-table's own simulator, no circuit run.
EXACT_BACKEND: str = "exact"


@dataclass(frozen=True)
class NoisyTable:
    """One condition's Q-table: each state's ⟨Z⟩ measured once and frozen (not re-drawn at each visit)."""

    condition: str
    backend: str
    backend_name: str
    shots: int  # 0: exact expectation values
    z: np.ndarray  # (2560, q)
    q: np.ndarray  # (2560, 5)
    states: np.ndarray  # indices of the states whose circuit ran; the other rows are the exact ones
    job_ids: tuple[str, ...] = ()
    seconds: float = 0.0  # the batched jobs, from binding the parameters to the results
    circuit: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class NoisyEval:
    """The noisy evaluation: each condition's table, its test episodes, and one summary row each."""

    tables: dict[str, NoisyTable]
    episodes: dict[str, pd.DataFrame]
    summary: pd.DataFrame
    rates: np.ndarray  # (2560, q) circuit inputs of every state


def batch_seed(seed: int, condition: str, job: int) -> int:
    """Simulator seed of one batched job of a condition; Aer derives each circuit's own seed from it."""
    entropy = [seed, NOISY_CONDITIONS.index(condition), job]
    return int(np.random.SeedSequence(entropy, spawn_key=(1,)).generate_state(1, np.uint32)[0]) + 1


def job_chunks(states: np.ndarray, config: HardwareConfig) -> list[np.ndarray]:
    """The states of each batched job: :data:`LOCAL_JOB_STATES` at most on a local simulator, else all."""
    size = LOCAL_JOB_STATES if config.local else max(states.size, 1)
    return [states[start : start + size] for start in range(0, states.size, size)]


def backend_table(
    network: QSNN,
    rates: np.ndarray,
    exact: NoisyTable,
    states: np.ndarray,
    backend: BackendV2,
    config: HardwareConfig,
    condition: str,
    threads: int = 1,
) -> NoisyTable:
    """The Q-table whose rows ``states`` come from ``backend``: their circuits in one PUB per job (see job_chunks)."""
    hp = network.hparams
    vqc = qiskit_circuit(hp.n_qubits, hp.n_layers)
    isa = transpile_vqc(vqc.circuit, backend, config)
    layout = layout_of(isa, hp.n_qubits)
    with execution_mode(backend, layout["physical_qubits"], config, threads) as mode:
        runner = CircuitRunner(vqc, isa, network_angles(network), mode, config)
        started = time.perf_counter()
        jobs = [runner.expvals(rates[chunk], batch_seed(config.seed, condition, job))
                for job, chunk in enumerate(job_chunks(states, config))]  # fmt: skip
        seconds = time.perf_counter() - started
    z_states = np.concatenate([evs for evs, _, _ in jobs])
    z, q = exact.z.copy(), exact.q.copy()
    z[states], q[states] = z_states, head_qs(network, z_states)
    job_ids = tuple(job_id for _, job_id, _ in jobs)
    metrics = circuit_metrics(isa, layout)
    return NoisyTable(condition, config.backend, backend.name, jobs[0][2], z, q, states, job_ids, seconds, metrics)


def noisy_summary_row(noisy: NoisyTable, exact: NoisyTable, episodes: pd.DataFrame) -> dict[str, Any]:
    """One condition's summary: SR, SPL, PL, TR ± SE, and how far its table lies from the exact one."""
    states = noisy.states
    changed = greedy_policy(noisy.q[states]) != greedy_policy(exact.q[states])
    return {
        "condition": noisy.condition, "backend": noisy.backend, "backend_name": noisy.backend_name,
        "shots": noisy.shots, **summarize(episodes), "n_states": int(states.size),
        "changed_actions": float(changed.mean()),
        "mean_abs_z_error": float(np.abs(noisy.z[states] - exact.z[states]).mean()),
        "job_ids": list(noisy.job_ids), "seconds": noisy.seconds,
    }  # fmt: skip


def run_noisy_eval(
    network: QNetwork,
    table: np.ndarray,
    env_config: EnvConfig,
    config: HardwareConfig,
    encoding_seed: int,
    seeds: Iterable[int],
    threads: int = 1,
    states: Iterable[int] | None = None,
    mask_invalid: bool = True,
) -> NoisyEval:
    """The Q-table exact, with shot noise alone and on ``config.backend``, each played greedily on ``seeds``.

    Every noisy table holds one measured realisation per state, frozen (see the module docstring).
    ``states`` is for tests only (the pipeline runs all 2560): it restricts the circuits run to
    those state indices, the other rows keeping their exact values.
    """
    device = open_backend(config)  # first, so missing credentials fail before any work
    network = check_qsnn(network)
    rates_t = circuit_inputs(network, encoding_seed)
    z_exact, q_exact = exact_outputs(network, rates_t)
    check_matches_table(q_exact, table)
    rates = rates_t.double().numpy()
    every = np.arange(state_codec.NUM_STATES)
    chosen = every if states is None else np.unique(np.fromiter(states, dtype=int))
    exact = NoisyTable("exact", EXACT_BACKEND, "qspirl.vqc", 0, z_exact, np.asarray(table, dtype=float), every)
    noiseless = replace(config, backend=NOISELESS)
    tables = {
        "exact": exact,
        "shot_noise": backend_table(network, rates, exact, chosen, open_backend(noiseless), noiseless,
                                    "shot_noise", threads),
        "device_noise": backend_table(network, rates, exact, chosen, device, config, "device_noise", threads),
    }  # fmt: skip
    seeds = [int(seed) for seed in seeds]
    episodes = {name: evaluate_policy(noisy.q, env_config, seeds, mask_invalid) for name, noisy in tables.items()}
    rows = [noisy_summary_row(tables[name], exact, episodes[name]) for name in NOISY_CONDITIONS]
    return NoisyEval(tables, episodes, pd.DataFrame(rows, columns=list(NOISY_COLUMNS)), rates)


# ----------------------------------------------------------------------------------------------
# Outputs: Parquet, JSON, LaTeX, figure
# ----------------------------------------------------------------------------------------------


def _tt(text: str) -> str:
    """``text`` in typewriter type, LaTeX-escaped."""
    return r"\texttt{" + text.replace("_", r"\_") + "}"


def hardware_latex(metrics: Mapping[str, Any]) -> str:
    """The hardware episode's metrics as a booktabs ``tabular`` (a fragment for a ``table`` float)."""
    lines = [r"\begin{tabular}{lrrrrrr}", r"\toprule",
             r"\textbf{Backend} & \textbf{Shots} & \textbf{SR} & \textbf{SPL} & \textbf{PL (m)} & "
             r"\textbf{TR} & \textbf{Agreement} \\", r"\midrule"]  # fmt: skip
    if metrics["skipped"]:
        lines.append(r"\multicolumn{7}{c}{hardware run skipped (" + _tt("hardware.backend: none") + r")} \\")
    else:
        cells = [_tt(metrics["backend"]), str(metrics["shots"]), format_number(metrics["sr"], 0),
                 format_number(metrics["spl"], 4), format_number(metrics["pl"], 2),
                 format_number(metrics["tr"], 3), format_number(metrics["action_agreement"], 3)]  # fmt: skip
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    if not metrics["skipped"]:
        layout = metrics["layout"]
        lines.append(
            f"% seed {metrics['seed']}, outcome {metrics['outcome']} after {metrics['steps']} steps; "
            f"transpiled depth {metrics['transpiled_depth']}, {metrics['two_qubit_gates']} two-qubit gates, "
            f"physical qubits {layout['physical_qubits']}; Agreement: share of steps whose action equals "
            "the exact simulator's"
        )
    return "\n".join(lines) + "\n"


def hardware_figure(env_config: EnvConfig, run: HardwareRun) -> Figure:
    """The hardware episode's trajectory on its layout, or a panel saying the run was skipped."""
    figure = Figure(figsize=(4.2, 4.6), layout="constrained")
    ax = figure.add_subplot()
    if run.metrics["skipped"]:
        ax.text(0.5, 0.5, "hardware run skipped\n(hardware.backend: none)", ha="center", va="center")
        ax.set_axis_off()
        return figure
    draw_trajectory(ax, env_config, run.episode)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    metrics = run.metrics
    figure.suptitle(f"QSNN on {metrics['backend_name']}, {metrics['shots']} shots per circuit", fontsize=9)
    return figure


def write_outputs(
    run: HardwareRun,
    env_config: EnvConfig,
    meta: Mapping[str, Any],
    episode_path: str | Path,
    metrics_path: str | Path,
    tex_path: str | Path,
    pdf_path: str | Path,
    png_path: str | Path,
) -> None:
    """Write every output of the hardware rule, each atomically, with ``meta`` as provenance."""
    write_parquet(episode_path, run.steps, {**meta, "metrics": run.metrics})
    write_json(metrics_path, {**run.metrics, "provenance": dict(meta)})
    text = hardware_latex(run.metrics)
    write_atomic(tex_path, lambda tmp: tmp.write_text(text))
    save_figure(hardware_figure(env_config, run), pdf_path, png_path)


def noisy_latex(summary: pd.DataFrame) -> str:
    """The noisy evaluation, one row per condition, as a booktabs ``tabular`` (a fragment for a ``table``)."""
    keys = ("sr", "spl", "pl", "tr")
    header = [r"\textbf{Condition}", r"\textbf{Backend}", r"\textbf{Shots}", *(METRICS[key][0] for key in keys),
              r"\textbf{Changed}"]  # fmt: skip
    lines = [r"\begin{tabular}{llrccccr}", r"\toprule", " & ".join(header) + r" \\", r"\midrule"]
    for row in summary.to_dict("records"):
        cells = [NOISY_LABELS[row["condition"]], _tt(row["backend"]), str(row["shots"]) if row["shots"] else MISSING,
                 *(format_mean_se(row[key], row[f"{key}_se"], METRICS[key][1], METRICS[key][2]) for key in keys),
                 format_number(row["changed_actions"], 3)]  # fmt: skip
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    episodes, circuits = int(summary["n_episodes"].max()), int(summary["n_states"].min())
    lines.append(
        f"% each noisy row: {circuits} circuits (one per state) in batched Estimator jobs, each state's <Z> "
        f"measured once and frozen into a Q-table (one noisy draw per state, not fresh noise at every visit), "
        f"played greedily on {episodes} test seeds; Changed: share of those states whose greedy action "
        "differs from the exact table's"
    )
    return "\n".join(lines) + "\n"


def write_noisy_outputs(
    result: NoisyEval,
    meta: Mapping[str, Any],
    summary_path: str | Path,
    tables_path: str | Path,
    episode_paths: Mapping[str, str | Path],
    tex_path: str | Path,
) -> None:
    """Write the noisy evaluation: summary, tables (.npz), per-condition episodes, LaTeX; ``meta`` as provenance."""
    tables = result.tables
    circuits = {name: noisy.circuit for name, noisy in tables.items() if noisy.circuit}
    common = {**meta, "method": NOISY_METHOD}
    write_parquet(summary_path, result.summary, {**common, "circuits": circuits})
    arrays = {f"{kind}_{name}": getattr(noisy, kind) for name, noisy in tables.items() for kind in ("q", "z", "states")}
    with atomic_path(tables_path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, rates=result.rates, **arrays, meta=np.array(json.dumps(common, default=str)))
    for name, noisy in tables.items():
        episode_meta = {**common, "condition": name, "backend": noisy.backend, "shots": noisy.shots}
        write_parquet(episode_paths[name], result.episodes[name], episode_meta)
    text = noisy_latex(result.summary)
    write_atomic(tex_path, lambda tmp: tmp.write_text(text))
