"""The hardware run (paper §IV-D): exact branch = Q-table, backends agree with it, outputs, credentials;
and the noisy Q-table over the test set (batched circuits, shot-noise bound, outputs)."""

import copy
import importlib
import json
import logging
import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from qiskit import QuantumCircuit
from qiskit.quantum_info import SparsePauliOp, Statevector
from qiskit_aer import AerSimulator
from qiskit_ibm_runtime.fake_provider import FakeManilaV2

from qspirl import hardware
from qspirl.agents.networks import build_network
from qspirl.agents.vqc import pennylane_qnode, qiskit_circuit
from qspirl.artefacts import parquet_meta, read_parquet
from qspirl.env.grid import EnvConfig
from qspirl.errors import ArtefactError, ConfigError, CredentialsError, MissingExtraError
from qspirl.evaluation.evaluate import EPISODE_COLUMNS, evaluate_policy
from qspirl.evaluation.metrics import of_protocol, summarize
from qspirl.hardware.backends import (
    active_qubits,
    device_noise_model,
    fake_backend,
    layout_of,
    local_simulator,
    open_backend,
    transpile_vqc,
)
from qspirl.hardware.config import HardwareConfig
from qspirl.hardware.episode import STEP_COLUMNS, run_hardware_episode, skipped_run
from qspirl.hardware.exact import check_matches_table, check_qsnn, circuit_inputs, exact_outputs, network_angles
from qspirl.hardware.noisy import (
    LOCAL_JOB_STATES,
    NOISY_COLUMNS,
    NOISY_CONDITIONS,
    batch_seed,
    evaluated_states,
    job_chunks,
    run_noisy_eval,
)
from qspirl.hardware.outputs import hardware_latex, noisy_latex, write_noisy_outputs, write_outputs
from qspirl.hardware.runner import CircuitRunner, precision_for, shot_seed
from qspirl.training.config import TrainConfig
from qspirl.training.conversion import build_qtable, load_model, network_from_payload
from qspirl.training.qtable import greedy_policy
from qspirl.training.trainer import train

ENV20 = EnvConfig.for_size(20)
# init: firing, so that the barely trained network's circuit inputs depend on the state and the spike draw
# (PyTorch's default initialisation, the default, starts this config's spiking layers silent).
QSNN_HPARAMS = {"f_max": 100, "num_steps": 5, "dt": 0.1, "tau_mem": 0.04, "tau_syn": 0.01, "init": "firing"}
ENCODING_SEED = 0


pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A QSNN after two training episodes (no updates: fast), and its Q-table."""
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("qsnn")
    model = train("qsnn", QSNN_HPARAMS, ENV20, TrainConfig(episodes=2, learning_starts=10_000), 1, out)
    table = build_qtable(model, ENCODING_SEED)
    return network_from_payload(load_model(model)), table


def out_paths(directory: Path) -> dict[str, Path]:
    names = {"episode_path": "episode.parquet", "metrics_path": "metrics.json", "tex_path": "hardware.tex",
             "pdf_path": "trajectory.pdf", "png_path": "trajectory.png"}  # fmt: skip
    return {key: directory / name for key, name in names.items()}


# ----------------------------------------------------------------------------------------------
# Configuration
# ----------------------------------------------------------------------------------------------


def test_config_defaults_and_errors():
    config = HardwareConfig.from_dict({"backend": "fake_fez", "shots": 1024, "seed": 2000, "max_steps": None})
    assert config == HardwareConfig()
    assert (config.optimization_level, config.seed_transpiler, config.resilience_level) == (1, 1, 0)
    assert config.local and not config.skipped and HardwareConfig(backend="none").skipped
    assert not HardwareConfig(backend="ibm_fez").local
    pinned = HardwareConfig.from_dict({"initial_layout": [3, 2, 1, 0]})
    assert pinned.initial_layout == (3, 2, 1, 0) and pinned.to_dict()["initial_layout"] == [3, 2, 1, 0]
    with pytest.raises(ConfigError, match=r"hardware keys \['shot'\] are unknown"):
        HardwareConfig.from_dict({"shot": 10})
    with pytest.raises(ConfigError, match="optimization_level=4"):
        HardwareConfig(optimization_level=4)
    with pytest.raises(ConfigError, match="channel='ibm_quantum'"):
        HardwareConfig(channel="ibm_quantum")


@pytest.mark.parametrize("module", ["qiskit", "qiskit_aer", "qiskit_ibm_runtime"])
def test_without_qiskit_the_circuit_modules_name_the_extra_to_install(monkeypatch, module):
    """The modules that run circuits name ``qspirl[hardware]``; the config and backend names load (planning)."""
    for name in [name for name in sys.modules if name.startswith("qspirl.hardware")]:
        monkeypatch.delitem(sys.modules, name)  # restored afterwards, as the other tests use them
    monkeypatch.setitem(sys.modules, module, None)  # as if it were not installed
    with pytest.raises(MissingExtraError, match=re.escape(f"needs {module}: pip install 'qspirl[hardware]'")):
        importlib.import_module("qspirl.hardware.backends")
    assert not [name for name in sys.modules if name.startswith("qspirl.hardware.")]  # nothing half-imported
    assert importlib.import_module("qspirl.hardware.config").HardwareConfig(backend="aer").backend == "aer"


def test_precision_gives_exactly_the_shots_and_seeds_are_never_zero():
    for shots in range(1, 3000):
        assert math.ceil(1.0 / precision_for(shots) ** 2) == shots
    seeds = {shot_seed(2000, step) for step in range(300)}
    assert len(seeds) == 300 and min(seeds) >= 1


# ----------------------------------------------------------------------------------------------
# The exact branch
# ----------------------------------------------------------------------------------------------


def test_exact_branch_reproduces_the_qtable_rows_exactly(trained):
    network, table = trained
    rates = circuit_inputs(network, ENCODING_SEED)
    assert rates.shape == (2560, 8) and float(rates.min()) >= 0 and float(rates.max()) <= 1
    z_exact, q_exact = exact_outputs(network, rates)
    assert z_exact.shape == (2560, 8) and np.array_equal(q_exact, table)
    assert torch.equal(circuit_inputs(network, ENCODING_SEED), rates)
    assert not torch.equal(circuit_inputs(network, ENCODING_SEED + 1), rates)
    check_matches_table(q_exact, table)
    with pytest.raises(ArtefactError, match="rerun the qtable rule"):
        check_matches_table(q_exact + 1e-3, table)


def test_only_a_qsnn_runs_on_hardware():
    torch.manual_seed(0)
    with pytest.raises(ArtefactError, match="needs a trained QSNN, got a mlp model"):
        check_qsnn(build_network("mlp"))


# ----------------------------------------------------------------------------------------------
# Circuits on backends
# ----------------------------------------------------------------------------------------------


def test_transpiled_circuit_equals_pennylane_on_its_layout(trained):
    """FakeFez's ISA circuit, restricted to the qubits it uses, is the VQC with qubit i at final[i]."""
    network, _ = trained
    config = HardwareConfig()
    vqc = qiskit_circuit()
    isa = transpile_vqc(vqc.circuit, open_backend(config), config)
    layout = layout_of(isa, 8)
    used = layout["physical_qubits"]
    assert len(used) == 8 and sorted(layout["final"]) == used  # 8 logical on 8 physical qubits
    scaling, weights = network_angles(network)
    x = np.random.default_rng(3).random(8)
    bound = isa.assign_parameters(vqc.parameter_values(x, scaling, weights))
    compact = QuantumCircuit(len(used), global_phase=bound.global_phase)
    position = {physical: i for i, physical in enumerate(used)}
    for instruction in bound.data:
        compact.append(instruction.operation, [position[bound.find_bit(q).index] for q in instruction.qubits])
    where = [position[physical] for physical in layout["final"]]
    reference = QuantumCircuit(len(used)).compose(vqc.bind(x, scaling, weights), qubits=where)
    assert Statevector(compact).equiv(Statevector(reference))
    state = Statevector(compact)
    measured = [state.expectation_value(SparsePauliOp.from_sparse_list([("Z", [c], 1.0)], len(used))).real
                for c in where]  # fmt: skip
    qnode = pennylane_qnode()
    as_torch = [torch.tensor(a, dtype=torch.float64) for a in (x, scaling, weights)]
    expected = torch.stack(list(qnode(*as_torch))).numpy()
    np.testing.assert_allclose(measured, expected, atol=1e-9)
    runner = CircuitRunner(vqc, isa, (scaling, weights), local_simulator(AerSimulator(), used), config)
    for i, observable in enumerate(runner.observables):
        assert np.flatnonzero(observable.paulis.z[0]).tolist() == [layout["final"][i]]


def test_noiseless_aer_agrees_with_the_exact_simulator_within_shot_noise(trained):
    network, table = trained
    shots = 20_000
    config = HardwareConfig(backend="aer", shots=shots)
    vqc = qiskit_circuit()
    backend = open_backend(config)
    isa = transpile_vqc(vqc.circuit, backend, config)
    rates = circuit_inputs(network, ENCODING_SEED)
    z_exact, _ = exact_outputs(network, rates)
    runner = CircuitRunner(vqc, isa, network_angles(network), local_simulator(backend, active_qubits(isa)), config)
    bound = 5 / math.sqrt(shots)  # 5 standard deviations of a ±1 mean over `shots` samples, at most
    for step, state in enumerate(np.random.default_rng(0).choice(2560, size=12, replace=False)):
        z, job_id, executed = runner.expval(rates[state].double().numpy(), step)
        assert executed == shots and job_id
        assert np.max(np.abs(z - z_exact[state])) < bound


def test_noiseless_aer_episode_takes_the_qtables_actions(trained):
    network, table = trained
    run = run_hardware_episode(network, table, ENV20, HardwareConfig(backend="aer", shots=200_000, max_steps=20),
                               ENCODING_SEED, mask_invalid=False)  # fmt: skip
    assert run.metrics["protocol"] == "unmasked"
    steps = run.steps
    greedy = greedy_policy(table)[steps["state_index"].to_numpy()]
    assert len(steps) == run.metrics["steps"] >= 1
    assert steps["action_exact"].tolist() == greedy.tolist() == steps["action_backend"].tolist()
    assert run.metrics["action_agreement"] == 1.0 and run.metrics["n_disagreements"] == 0
    assert run.episode["actions"] == steps["action_backend"].tolist()
    np.testing.assert_array_equal(np.stack(steps["q_exact"]), table[steps["state_index"]])
    assert np.max(np.abs(np.stack(steps["z_backend"]) - np.stack(steps["z_exact"]))) < 5 / math.sqrt(200_000)


def test_fake_fez_runs_an_episode_end_to_end(trained, tmp_path):
    network, table = trained
    config = HardwareConfig(shots=256, max_steps=3)
    run = run_hardware_episode(network, table, ENV20, config, ENCODING_SEED)
    metrics = run.metrics
    assert metrics["backend"] == metrics["backend_name"] == "fake_fez" and metrics["shots"] == 256
    assert 1 <= metrics["steps"] <= 3 and len(metrics["job_ids"]) == metrics["steps"]
    assert len(set(metrics["job_ids"])) == metrics["steps"]
    assert len(metrics["layout"]["physical_qubits"]) == 8
    assert metrics["two_qubit_gates"] == metrics["count_ops"]["cz"] > 0 and metrics["transpiled_depth"] > 0
    assert set(run.steps["shots"]) == {256}
    # device noise plus shot noise: close to the exact values, but not equal to them
    error = np.abs(np.stack(run.steps["z_backend"]) - np.stack(run.steps["z_exact"]))
    assert 0 < error.max() < 0.5
    paths = out_paths(tmp_path)
    write_outputs(run, ENV20, {"config": {"test": True}}, **paths)
    frame = read_parquet(paths["episode_path"])
    assert list(frame.columns) == list(STEP_COLUMNS) and len(frame) == metrics["steps"]
    assert parquet_meta(paths["episode_path"])["metrics"]["steps"] == metrics["steps"]
    written = json.loads(paths["metrics_path"].read_text())
    assert {"sr", "spl", "pl", "tr", "job_ids", "transpiled_depth", "two_qubit_gates", "layout",
            "action_agreement", "provenance"} <= set(written)  # fmt: skip
    tex = paths["tex_path"].read_text()
    assert r"\toprule" in tex and r"\texttt{fake\_fez} & 256 &" in tex
    assert paths["pdf_path"].read_bytes()[:4] == b"%PDF" and paths["png_path"].stat().st_size > 0


def test_the_episode_logs_every_step_and_each_job_id_as_it_is_submitted(trained, caplog, capsys):
    network, table = trained
    with caplog.at_level(logging.INFO, logger="qspirl.hardware"):
        run = run_hardware_episode(network, table, ENV20, HardwareConfig(shots=128, max_steps=3), ENCODING_SEED,
                                   progress=True)  # fmt: skip
    messages = [record.getMessage() for record in caplog.records]
    assert len(run.steps) >= 1
    for row in run.steps.to_dict("records"):
        z_error = np.abs(np.subtract(row["z_backend"], row["z_exact"])).mean()
        step = (f"step {row['step']}: state {row['state_index']}, action {row['action_backend']} on the backend, "
                f"{row['action_exact']} on the exact branch ({'agree' if row['agree'] else 'differ'}), "
                f"mean |Δ⟨Z⟩| {z_error:.4f}, ")  # fmt: skip
        submitted = messages.index(f"step {row['step']}: job {row['job_id']} submitted")
        assert submitted < next(i for i, message in enumerate(messages) if message.startswith(step))
    assert any(message.startswith("episode over: ") for message in messages)
    assert "hardware fake_fez" in capsys.readouterr().err  # the progress bar


def test_the_restricted_noise_model_is_the_fake_devices_on_the_kept_qubits():
    fake = FakeManilaV2()
    full = fake._get_noise_model_from_backend_v2()  # private: how FakeBackendV2 builds its own model
    kept = {0, 1, 2}
    small = device_noise_model(fake, kept)
    expected = {(name, qubits): error for name, errors in full._local_quantum_errors.items()
                for qubits, error in errors.items() if set(qubits) <= kept}  # fmt: skip
    actual = {(name, qubits): error for name, errors in small._local_quantum_errors.items()
              for qubits, error in errors.items()}  # fmt: skip
    assert actual.keys() == expected.keys() and ("cx", (0, 1)) in actual
    assert all(actual[key] == expected[key] for key in expected)
    assert small._local_readout_errors == {q: e for q, e in full._local_readout_errors.items() if set(q) <= kept}
    assert small.basis_gates == full.basis_gates


# ----------------------------------------------------------------------------------------------
# IBM backends, skipping, LaTeX
# ----------------------------------------------------------------------------------------------


def test_an_ibm_backend_without_credentials_fails_naming_the_variables(trained, monkeypatch):
    network, table = trained
    monkeypatch.delenv("QISKIT_IBM_TOKEN", raising=False)
    monkeypatch.delenv("QISKIT_IBM_INSTANCE", raising=False)

    def no_network(*args, **kwargs):
        raise AssertionError("QiskitRuntimeService must not be contacted without a token")

    monkeypatch.setattr(hardware.backends, "QiskitRuntimeService", no_network)
    with pytest.raises(CredentialsError, match="QISKIT_IBM_TOKEN is not set.*QISKIT_IBM_INSTANCE"):
        open_backend(HardwareConfig(backend="ibm_fez"))
    with pytest.raises(CredentialsError, match="'ibm_fez', an IBM Quantum backend"):
        run_hardware_episode(network, table, ENV20, HardwareConfig(backend="ibm_fez"), ENCODING_SEED)


@pytest.mark.filterwarnings("ignore:The resilience_level option has no effect in local testing mode")
def test_an_ibm_backend_runs_its_steps_in_a_session(trained, monkeypatch):
    """The IBM path with the service faked: it hands out a local Aer backend, so no network is used."""
    network, table = trained
    monkeypatch.setenv("QISKIT_IBM_TOKEN", "secret")
    monkeypatch.setenv("QISKIT_IBM_INSTANCE", "crn:test")
    calls = {}

    class FakeService:
        def __init__(self, **kwargs):
            calls["service"] = kwargs

        def backend(self, name):
            calls["backend"] = name
            return AerSimulator()

    class RecordingSession(hardware.backends.Session):
        def __enter__(self):
            calls["session"] = True
            return super().__enter__()

    monkeypatch.setattr(hardware.backends, "QiskitRuntimeService", FakeService)
    monkeypatch.setattr(hardware.backends, "Session", RecordingSession)
    config = HardwareConfig(backend="ibm_test", shots=4096, max_steps=2)
    run = run_hardware_episode(network, table, ENV20, config, ENCODING_SEED)
    assert calls == {"service": {"channel": "ibm_quantum_platform", "token": "secret", "instance": "crn:test"},
                     "backend": "ibm_test", "session": True}  # fmt: skip
    assert run.metrics["backend"] == "ibm_test" and run.metrics["backend_name"] == "aer_simulator"
    assert set(run.steps["shots"]) == {4096}  # default_shots, not a precision, on IBM backends


def test_a_skipped_run_says_so_in_every_output(tmp_path):
    paths = out_paths(tmp_path)
    write_outputs(skipped_run(HardwareConfig(backend="none")), ENV20, {}, **paths)
    assert json.loads(paths["metrics_path"].read_text())["skipped"] is True
    assert len(read_parquet(paths["episode_path"])) == 0
    assert "hardware run skipped" in paths["tex_path"].read_text()
    assert paths["png_path"].exists() and paths["pdf_path"].exists()
    with pytest.raises(ConfigError, match="backend is none"):
        open_backend(HardwareConfig(backend="none"))


def test_latex_table_hand_checked():
    metrics = {
        "skipped": False, "backend": "ibm_fez", "shots": 1024, "sr": 1.0, "spl": 0.81894, "pl": 19.7487,
        "tr": 0.69231, "action_agreement": 0.95, "seed": 2000, "outcome": "goal", "steps": 26,
        "transpiled_depth": 1119, "two_qubit_gates": 204, "layout": {"physical_qubits": [1, 2]},
    }  # fmt: skip
    lines = hardware_latex(metrics).splitlines()
    assert lines[0] == r"\begin{tabular}{lrrrrrr}" and lines[1] == r"\toprule"
    assert lines[4] == r"\texttt{ibm\_fez} & 1024 & 1 & 0.8189 & 19.75 & 0.692 & 0.950 \\"
    assert lines[5:7] == [r"\bottomrule", r"\end{tabular}"] and lines[7].startswith("% seed 2000, outcome goal")


# ----------------------------------------------------------------------------------------------
# The noisy Q-table over the test set
# ----------------------------------------------------------------------------------------------


def identity_head(network):
    """A copy of ``network`` whose head gives Q_a = ⟨Z_a⟩ exactly (ReLU(z) − ReLU(−z)): |ΔQ| = |Δz|."""
    network = copy.deepcopy(network)
    first, _, last = network.post
    q = first.in_features
    assert first.out_features >= 2 * q
    with torch.no_grad():
        for layer in (first, last):
            layer.weight.zero_()
            layer.bias.zero_()
        first.weight[:q] = torch.eye(q)
        first.weight[q : 2 * q] = -torch.eye(q)
        last.weight[:, :q] = torch.eye(5, q)
        last.weight[:, q : 2 * q] = -torch.eye(5, q)
    return network


def test_noisy_eval_config_and_seeds():
    assert HardwareConfig(backend="aer").local and HardwareConfig(backend="fake_manila").local
    assert fake_backend("fake_manila").name == "fake_manila" and fake_backend("fake_fez").num_qubits == 156
    with pytest.raises(ConfigError, match="'fake_nowhere' is not a fake device"):
        HardwareConfig(backend="fake_nowhere")
    assert HardwareConfig().noisy_eval is None and HardwareConfig().runs_noisy_eval
    assert HardwareConfig(backend="aer").runs_noisy_eval and not HardwareConfig(backend="none").runs_noisy_eval
    assert not HardwareConfig(backend="ibm_fez").runs_noisy_eval
    assert HardwareConfig.from_dict({"backend": "ibm_fez", "noisy_eval": True}).runs_noisy_eval
    assert not HardwareConfig(noisy_eval=False).runs_noisy_eval
    assert not HardwareConfig(backend="none", noisy_eval=True).runs_noisy_eval
    seeds = [batch_seed(2000, condition, job) for condition in NOISY_CONDITIONS for job in range(10)]
    assert len(set(seeds)) == 30 and min(seeds) >= 1 and batch_seed(2000, "device_noise", 0) == seeds[20]
    assert not set(seeds) & {shot_seed(2000, step) for step in range(300)}
    states = np.arange(2560)
    assert [chunk.size for chunk in job_chunks(states, HardwareConfig())] == [LOCAL_JOB_STATES] * 10
    assert np.array_equal(np.concatenate(job_chunks(states[::7], HardwareConfig())), states[::7])
    assert [chunk.size for chunk in job_chunks(states, HardwareConfig(backend="ibm_fez"))] == [2560]


def test_the_noisy_evaluation_runs_every_state_or_a_seeded_uniform_sample():
    assert np.array_equal(evaluated_states(HardwareConfig()), np.arange(2560))
    sample = evaluated_states(HardwareConfig(noisy_eval_states=64))
    assert sample.size == 64 and np.array_equal(sample, np.unique(sample)) and 0 <= sample[0] and sample[-1] < 2560
    assert np.array_equal(sample, evaluated_states(HardwareConfig(noisy_eval_states=64, shots=7)))  # seed only
    assert not np.array_equal(sample, evaluated_states(HardwareConfig(noisy_eval_states=64, seed=2001)))
    assert np.array_equal(evaluated_states(HardwareConfig(noisy_eval_states=2560)), np.arange(2560))
    # spread over the table: each quarter of the indices holds some of the 640 sampled
    quarters = np.bincount(evaluated_states(HardwareConfig(noisy_eval_states=640)) // 640, minlength=4)
    assert quarters.sum() == 640 and quarters.min() > 100
    with pytest.raises(ConfigError, match="noisy_eval_states=2561: the Q-table has 2560 states"):
        HardwareConfig(noisy_eval_states=2561)
    with pytest.raises(ConfigError, match=r"noisy_eval_states=0 must be ≥ 1 \(null: every state\)"):
        HardwareConfig(noisy_eval_states=0)


def test_noiseless_aer_noisy_table_keeps_the_actions_outside_the_shot_noise_band(trained, monkeypatch):
    """With Q_a = ⟨Z_a⟩ each Q stays within 6σ ≤ 6/√shots of the exact one, so only near-ties may flip."""
    monkeypatch.setattr(hardware.noisy, "LOCAL_JOB_STATES", 16)  # 4 jobs of 16 states: their order is kept
    network = identity_head(trained[0])
    rates = circuit_inputs(network, ENCODING_SEED)
    _, table = exact_outputs(network, rates)
    shots, states = 20_000, np.arange(0, 2560, 40)
    config = HardwareConfig(backend="aer", shots=shots)
    result = run_noisy_eval(network, table, ENV20, config, ENCODING_SEED, [2000, 2001], states=states)
    bound = 6 / math.sqrt(shots)
    exact_actions = greedy_policy(table)
    top2 = np.sort(table, axis=1)[:, -2:]
    clear = states[top2[states, 1] - top2[states, 0] > 2 * bound]  # gap beyond the noise band
    assert clear.size >= 0.7 * states.size
    for condition in ("shot_noise", "device_noise"):  # backend aer: both noiseless
        noisy = result.tables[condition]
        assert noisy.shots == shots and noisy.backend == "aer" and len(set(noisy.job_ids)) == 4
        assert np.array_equal(noisy.states, states)
        assert np.max(np.abs(noisy.z[states] - result.tables["exact"].z[states])) < bound
        np.testing.assert_allclose(noisy.q[states], noisy.z[states, :5], atol=1e-6)
        others = np.setdiff1d(np.arange(2560), states)
        assert np.array_equal(noisy.q[others], table[others])  # rows whose circuit did not run stay exact
        actions = greedy_policy(noisy.q)
        assert np.array_equal(actions[clear], exact_actions[clear])
        row = result.summary.set_index("condition").loc[condition]
        assert row["changed_actions"] == np.mean(actions[states] != exact_actions[states])
        assert row["changed_actions"] <= 1 - clear.size / states.size
        assert row["n_states"] == states.size
    assert not np.array_equal(result.tables["shot_noise"].z, result.tables["device_noise"].z)  # own seeds


def test_device_noise_eval_runs_end_to_end_and_writes_its_outputs(trained, tmp_path):
    network, table = trained
    seeds, states = [2000, 2001, 2002], np.arange(0, 2560, 80)  # 32 circuits: the full 2560 take minutes
    result = run_noisy_eval(network, table, ENV20, HardwareConfig(shots=256), ENCODING_SEED, seeds, states=states)
    summary = result.summary
    assert list(summary.columns) == list(NOISY_COLUMNS) and list(summary["condition"]) == list(NOISY_CONDITIONS)
    assert list(summary["backend"]) == ["exact", "aer", "fake_fez"] and list(summary["shots"]) == [0, 256, 256]
    exact_episodes = evaluate_policy(table, ENV20, seeds)
    for key, value in summarize(of_protocol(exact_episodes, "unmasked")).items():
        assert summary.loc[0, key] == pytest.approx(value, nan_ok=True)
    masked = summarize(of_protocol(exact_episodes, "masked"))
    assert (summary["protocol"] == "unmasked").all() and summary.loc[0, "sr_unmasked"] == summary.loc[0, "sr"]
    assert summary.loc[0, "sr_masked"] == masked["sr"] and summary.loc[0, "spl_masked"] == pytest.approx(masked["spl"])
    assert summary.loc[0, "changed_actions"] == 0 and summary.loc[0, "n_states"] == 2560
    device = result.tables["device_noise"]
    assert device.circuit["layout"]["physical_qubits"] and device.circuit["two_qubit_gates"] > 0
    error = np.abs(device.z[states] - result.tables["exact"].z[states])
    assert 0 < error.max() < 0.5  # device noise plus shot noise: close, not equal
    names = {condition: tmp_path / f"noisy_eval_{condition}.parquet" for condition in NOISY_CONDITIONS}
    paths = {"summary_path": tmp_path / "noisy_eval.parquet", "tables_path": tmp_path / "noisy_qtables.npz",
             "episode_paths": names, "tex_path": tmp_path / "noisy_eval.tex"}  # fmt: skip
    write_noisy_outputs(result, {"config": {"test": True}}, **paths)
    written = read_parquet(paths["summary_path"])
    assert written.drop(columns=["job_ids"]).equals(summary.drop(columns=["job_ids"]))
    assert [list(ids) for ids in written["job_ids"]] == [[], list(result.tables["shot_noise"].job_ids),
                                                         list(device.job_ids)]  # fmt: skip
    assert "one noisy draw per state" in parquet_meta(paths["summary_path"])["method"]
    for condition, path in names.items():
        frame = read_parquet(path)
        assert list(frame.columns) == list(EPISODE_COLUMNS) and list(frame["seed"]) == seeds * 2
        assert frame["protocol"].tolist() == ["unmasked"] * 3 + ["masked"] * 3
        assert parquet_meta(path)["condition"] == condition
    scalars = ["seed", "outcome", "success", "steps", "path_length", "shortest_path_length", "spl", "turn_rate"]
    exact_frame = read_parquet(names["exact"])
    assert exact_frame[scalars].equals(exact_episodes[scalars])
    assert [list(actions) for actions in exact_frame["actions"]] == exact_episodes["actions"].tolist()
    with np.load(paths["tables_path"]) as data:
        assert np.array_equal(data["q_exact"], table) and np.array_equal(data["q_device_noise"], device.q)
        assert data["z_shot_noise"].shape == (2560, 8) and np.array_equal(data["states_device_noise"], states)
        assert data["rates"].shape == (2560, 8) and "method" in json.loads(str(data["meta"]))
    tex = paths["tex_path"].read_text()
    assert r"Device noise & \texttt{fake\_fez} & 256 &" in tex and "one noisy draw per state" in tex


def test_the_noisy_evaluation_gives_the_same_tables_on_one_thread_as_on_two(trained):
    # The noisy_eval rule asks for one thread, so that it runs beside training: Aer seeds each of a
    # job's circuits by the job's seed, however many run side by side.
    network, table = trained
    states, config = np.arange(0, 2560, 80), HardwareConfig(shots=128)
    one, two = (run_noisy_eval(network, table, ENV20, config, ENCODING_SEED, [2000], threads, states=states)
                for threads in (1, 2))  # fmt: skip
    for condition in ("shot_noise", "device_noise"):
        assert np.array_equal(one.tables[condition].z, two.tables[condition].z)


def test_the_noisy_evaluation_logs_each_batch_and_its_job_id(trained, monkeypatch, caplog, capsys):
    network, table = trained
    monkeypatch.setattr(hardware.noisy, "LOCAL_JOB_STATES", 16)  # 32 states: 2 batches per condition
    with caplog.at_level(logging.INFO, logger="qspirl.hardware"):
        result = run_noisy_eval(network, table, ENV20, HardwareConfig(shots=128), ENCODING_SEED, [2000],
                                states=np.arange(0, 2560, 80), progress=True)  # fmt: skip
    messages = [record.getMessage() for record in caplog.records]
    for condition in ("shot_noise", "device_noise"):
        job_ids = result.tables[condition].job_ids
        assert len(job_ids) == 2
        for batch, job_id in enumerate(job_ids, start=1):
            label = f"{condition} batch {batch}/2"
            submitted = messages.index(f"{label}: job {job_id} submitted")
            done = next(i for i, message in enumerate(messages) if message.startswith(f"{label}: 16 states done"))
            assert submitted < done
    bars = capsys.readouterr().err
    assert "shot_noise" in bars and "device_noise" in bars and "2/2" in bars


def test_noisy_eval_on_ibm_without_credentials_fails_before_any_circuit(trained, monkeypatch):
    network, table = trained
    monkeypatch.delenv("QISKIT_IBM_TOKEN", raising=False)
    monkeypatch.setattr(hardware.runner, "circuit_inputs", None)  # reached only after the backend opened
    with pytest.raises(CredentialsError, match="QISKIT_IBM_TOKEN is not set"):
        run_noisy_eval(network, table, ENV20, HardwareConfig(backend="ibm_fez", noisy_eval=True), ENCODING_SEED, [2000])


def test_noisy_latex_table_hand_checked():
    base = {"n_episodes": 100, "n_success": 96, "n_states": 2560, "backend_name": "", "mean_abs_z_error": 0.0,
            "job_ids": [], "seconds": 0.0, "sr_se": 0.0197, "spl": 0.81894, "spl_se": 0.01, "pl": 19.7487,
            "pl_se": 0.2, "tr": 0.69231, "tr_se": 0.012}  # fmt: skip
    rows = [{**base, "condition": "exact", "backend": "exact", "shots": 0, "sr": 0.96, "changed_actions": 0.0},
            {**base, "condition": "device_noise", "backend": "fake_fez", "shots": 1024, "sr": 0.9,
             "changed_actions": 0.0421875, "pl": float("nan")}]  # fmt: skip
    lines = noisy_latex(pd.DataFrame(rows, columns=list(NOISY_COLUMNS))).splitlines()
    assert lines[:2] == [r"\begin{tabular}{llrccccr}", r"\toprule"] and lines[3] == r"\midrule"
    assert lines[4] == (r"Exact (Q-table) & \texttt{exact} & -- & 0.960 $\pm$ 0.0197 & 0.8189 $\pm$ 0.0100 & "
                        r"19.7487 $\pm$ 0.2000 & 0.6923 $\pm$ 0.0120 & 0.000 \\")  # fmt: skip
    assert lines[5] == (r"Device noise & \texttt{fake\_fez} & 1024 & 0.900 $\pm$ 0.0197 & 0.8189 $\pm$ 0.0100 & "
                        r"-- & 0.6923 $\pm$ 0.0120 & 0.042 \\")  # fmt: skip
    assert lines[6:8] == [r"\bottomrule", r"\end{tabular}"]
    assert re.match(r"% each noisy row: 2560 circuits .*one noisy draw per state.* on 100 test seeds", lines[8])
