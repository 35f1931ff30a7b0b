"""The VQC's three implementations agree: PennyLane (reference), the torch simulator, Qiskit."""

from __future__ import annotations

import math

import numpy as np
import pennylane as qml
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from qiskit import QuantumCircuit
from qiskit.quantum_info import Operator, SparsePauliOp, Statevector

from qspirl.agents import vqc
from qspirl.agents.vqc import (
    BACKENDS,
    VQC,
    append_crot,
    expval_z,
    pennylane_expval_z,
    pennylane_qnode,
    qiskit_circuit,
    rot_matrices,
    z_observables,
)
from qspirl.errors import ConfigError

SHAPE = (3, 8, 3)


def random_case(seed: int, batch: int, n_qubits: int = 8, n_layers: int = 3):
    """Unbounded inputs (QMLP-like) and random parameters, float64."""
    generator = torch.Generator().manual_seed(seed)
    shape = (n_layers, n_qubits, 3)
    x = 2 * torch.randn(batch, n_qubits, generator=generator, dtype=torch.float64)
    scaling = torch.randn(shape, generator=generator, dtype=torch.float64)
    weights = 2 * math.pi * torch.rand(shape, generator=generator, dtype=torch.float64)
    return x, scaling, weights


def gradients(simulate, x, scaling, weights, projection):
    """Outputs and d(Σ projection·out)/d(x, scaling, weights), on fresh leaf copies."""
    leaves = [t.clone().requires_grad_() for t in (x, scaling, weights)]
    out = simulate(*leaves)
    return [out.detach(), *torch.autograd.grad((out * projection).sum(), leaves)]


# ---------------------------------------------------------------------------------------------
# Building blocks
# ---------------------------------------------------------------------------------------------


def test_rot_matrices_equal_pennylane_rot():
    angles = torch.tensor([[0.3, -1.2, 2.5, 4.0], [1.1, 0.0, -0.7, 3.3], [-2.0, 0.4, 5.9, -1.0]], dtype=torch.float64)
    ours = rot_matrices(*angles)  # (2, 2, 4)
    for n in range(angles.shape[1]):
        expected = qml.Rot.compute_matrix(*angles[:, n])
        torch.testing.assert_close(ours[:, :, n], torch.as_tensor(expected), rtol=0, atol=1e-14)


def test_hand_checked_values():
    # Zero angles make every CRot the identity: L=2 leaves H·H = I, so |0…0⟩ and ⟨Z_i⟩ = 1;
    # L=3 leaves one H, so ⟨Z_i⟩ = 0.
    x = torch.randn(2, 8, dtype=torch.float64)
    zeros = torch.zeros(2, 8, 3, dtype=torch.float64)
    torch.testing.assert_close(expval_z(x, zeros, zeros), torch.ones(2, 8, dtype=torch.float64))
    zeros = torch.zeros(SHAPE, dtype=torch.float64)
    torch.testing.assert_close(expval_z(x, zeros, zeros), torch.zeros(2, 8, dtype=torch.float64), rtol=0, atol=1e-15)
    # q=2, L=1: |++⟩ then CRY(θ) on 0 -> 1 (CRot(0, θ, 0)): ⟨Z_0⟩ = 0, ⟨Z_1⟩ = −sin θ / 2.
    theta = 0.7
    weights = torch.tensor([[[0.0, theta, 0.0], [0.0, 0.0, 0.0]]], dtype=torch.float64)
    out = expval_z(torch.zeros(1, 2, dtype=torch.float64), torch.zeros_like(weights), weights)
    torch.testing.assert_close(out, torch.tensor([[0.0, -math.sin(theta) / 2]], dtype=torch.float64))


def test_qnode_is_a_torch_qnode_with_the_documented_gates():
    qnode = pennylane_qnode()
    x, scaling, weights = random_case(0, 1)
    tape = qml.workflow.construct_tape(qnode)(x[0], scaling, weights)
    names = [op.name for op in tape.operations]
    assert names.count("Hadamard") == 3 * 8 and names.count("CRot") == 3 * 8
    assert [tuple(op.wires) for op in tape.operations if op.name == "CRot"][:8] == [(i, (i + 1) % 8) for i in range(8)]
    assert isinstance(qnode(x[0], scaling, weights)[0], torch.Tensor)


# ---------------------------------------------------------------------------------------------
# Torch simulator against PennyLane
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("seed", "batch"), [(0, 1), (1, 4), (2, 16), (3, 2)])
def test_torch_outputs_match_pennylane(seed, batch):
    x, scaling, weights = random_case(seed, batch)
    torch.testing.assert_close(
        expval_z(x, scaling, weights), pennylane_expval_z(x, scaling, weights), rtol=0, atol=1e-5
    )


@pytest.mark.parametrize(("seed", "batch"), [(10, 1), (11, 3), (12, 2)])
def test_torch_gradients_match_pennylane(seed, batch):
    x, scaling, weights = random_case(seed, batch)
    projection = torch.randn(batch, 8, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    ours = gradients(expval_z, x, scaling, weights, projection)
    reference = gradients(pennylane_expval_z, x, scaling, weights, projection)
    for name, a, b in zip(("out", "x", "scaling", "weights"), ours, reference, strict=True):
        assert a.shape == b.shape, name
        torch.testing.assert_close(a, b, rtol=0, atol=1e-5, msg=lambda m, n=name: f"{n}: {m}")
    assert reference[2].abs().max() > 0.1  # the comparison is not between two zeros


def test_spike_rate_inputs_match_pennylane():
    # QSNN inputs: rates in [0, 1], with exact 0 and 1 present.
    x = torch.tensor([[0.0, 1.0, 0.5, 0.25, 1.0, 0.0, 0.75, 0.125]], dtype=torch.float64)
    _, scaling, weights = random_case(5, 1)
    torch.testing.assert_close(
        expval_z(x, scaling, weights), pennylane_expval_z(x, scaling, weights), rtol=0, atol=1e-5
    )


@pytest.mark.parametrize(("n_qubits", "n_layers"), [(2, 1), (3, 2), (4, 3)])
def test_adjoint_gradients_pass_gradcheck(n_qubits, n_layers):
    x, scaling, weights = random_case(7, 2, n_qubits, n_layers)
    leaves = [t.requires_grad_() for t in (x, scaling, weights)]
    assert torch.autograd.gradcheck(expval_z, leaves, eps=1e-6, atol=1e-8)


def test_small_circuits_match_pennylane():
    for n_qubits, n_layers in [(2, 1), (3, 2), (5, 4)]:
        x, scaling, weights = random_case(8, 3, n_qubits, n_layers)
        qnode = pennylane_qnode(n_qubits, n_layers)
        expected = torch.stack(list(qnode(x, scaling, weights)), dim=-1)
        torch.testing.assert_close(expval_z(x, scaling, weights), expected, rtol=0, atol=1e-10)


def test_batch_rows_are_independent():
    x, scaling, weights = random_case(4, 5)
    rows = torch.cat([expval_z(x[i : i + 1], scaling, weights) for i in range(5)])
    torch.testing.assert_close(expval_z(x, scaling, weights), rows, rtol=0, atol=1e-14)


def test_float32_inputs_give_float32_outputs_and_gradients():
    x, scaling, weights = random_case(6, 4)
    leaves = [t.float().requires_grad_() for t in (x, scaling, weights)]
    out = expval_z(*leaves)
    out.sum().backward()
    assert out.dtype == torch.float32 and all(leaf.grad.dtype == torch.float32 for leaf in leaves)
    torch.testing.assert_close(out.double(), expval_z(x, scaling, weights), rtol=0, atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-50, 50), min_size=8, max_size=8), st.integers(0, 2**16))
def test_outputs_are_expectations_of_a_normalised_state(x, seed):
    _, scaling, weights = random_case(seed, 1)
    out = expval_z(torch.tensor([x], dtype=torch.float64), scaling, weights)
    assert out.shape == (1, 8) and bool((out.abs() <= 1 + 1e-12).all())


def test_shape_errors_name_the_expected_shape():
    _, scaling, weights = random_case(0, 1)
    with pytest.raises(ValueError, match=r"\(batch, 8\)"):
        expval_z(torch.zeros(2, 7, dtype=torch.float64), scaling, weights)
    with pytest.raises(ValueError, match="weights shape"):
        expval_z(torch.zeros(2, 8, dtype=torch.float64), scaling, weights[:2])


# ---------------------------------------------------------------------------------------------
# Qiskit
# ---------------------------------------------------------------------------------------------


def test_qiskit_crot_block_is_pennylanes_crot_including_phase():
    # A controlled gate's phase is physical: compare whole matrices, not up to a global phase.
    for phi, theta, omega in [(0.3, 1.1, -2.0), (math.pi, 0.0, math.pi), (2.5, -0.4, 0.9)]:
        circuit = QuantumCircuit(2)
        append_crot(circuit, phi, theta, omega, 0, 1)
        ours = Operator(circuit).reverse_qargs().data  # big-endian, wire 0 first, like PennyLane
        expected = qml.matrix(qml.CRot(phi, theta, omega, wires=[0, 1]))
        np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-14)


def test_z_observables_use_qiskit_little_endian_labels():
    assert z_observables(3)[0] == SparsePauliOp("IIZ")
    assert z_observables(3)[2] == SparsePauliOp("ZII")
    circuit = QuantumCircuit(3)
    circuit.x(1)  # logical wire 1 flipped
    values = [Statevector(circuit).expectation_value(op).real for op in z_observables(3)]
    np.testing.assert_allclose(values, [1.0, -1.0, 1.0])


def test_qiskit_circuit_exposes_parameters():
    vqc = qiskit_circuit()
    assert (len(vqc.inputs), len(vqc.scaling), len(vqc.weights)) == (8, 72, 72)
    assert vqc.circuit.num_parameters == 152 and vqc.circuit.num_qubits == 8
    assert dict(vqc.circuit.count_ops()) == {"h": 24, "crz": 48, "cry": 24}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_qiskit_statevector_matches_pennylane(seed):
    x, scaling, weights = random_case(20 + seed, 1)
    vqc = qiskit_circuit()
    state = Statevector(vqc.bind(x[0].numpy(), scaling.numpy(), weights.numpy()))
    ours = np.array([state.expectation_value(op).real for op in z_observables(8)])
    expected = pennylane_expval_z(x, scaling, weights)[0].numpy()
    np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-6)


def test_parameter_values_follow_circuit_parameter_order():
    x, scaling, weights = (t.numpy() for t in random_case(30, 2))
    vqc = qiskit_circuit(n_qubits=3, n_layers=2)
    x, scaling, weights = x[:, :3], scaling[:2, :3], weights[:2, :3]
    table = vqc.parameter_values(x, scaling, weights)
    assert table.shape == (2, 3 + 2 * 18)
    by_array = Statevector(vqc.circuit.assign_parameters(table[1]))
    by_dict = Statevector(vqc.bind(x[1], scaling, weights))
    np.testing.assert_allclose(by_array.data, by_dict.data, rtol=0, atol=1e-14)
    np.testing.assert_allclose(vqc.parameter_values(x[1], scaling, weights), table[1])
    with pytest.raises(ValueError, match="scaling needs 18 values"):
        vqc.parameter_dict(x[0], scaling[:1], weights)


# ---------------------------------------------------------------------------------------------
# The layer
# ---------------------------------------------------------------------------------------------


def test_layer_has_144_parameters_and_the_documented_init():
    torch.manual_seed(0)
    layer = VQC()
    assert sum(p.numel() for p in layer.parameters() if p.requires_grad) == 144
    assert layer.scaling.shape == layer.weights.shape == SHAPE
    for angles in (layer.scaling.detach(), layer.weights.detach()):
        assert 0 <= float(angles.min()) and float(angles.max()) < 2 * math.pi
        assert float(angles.max()) - float(angles.min()) > math.pi  # spread over the range, not a constant
    torch.manual_seed(0)
    ones = VQC(scaling_init="ones")
    assert sum(p.numel() for p in ones.parameters() if p.requires_grad) == 144
    assert bool((ones.scaling == 1).all())
    torch.manual_seed(0)
    assert torch.equal(ones.weights, VQC().scaling)  # weights drawn as the default's first draw


def test_default_init_draws_as_pennylane_torchlayer():
    """PennyLane's TorchLayer without init_method draws every weight uniformly in [0, 2π), in the order
    of weight_shapes: the authors' {"scaling": (L, q, 3), "weights": (L, q, 3)} gives our default's bits.
    The draw does not depend on the circuit, only on the QNode's signature (TorchLayer's ``inputs``)."""

    def circuit(inputs, scaling, weights):
        return [qml.expval(qml.PauliZ(0))]

    qnode = qml.qnode(qml.device("default.qubit", wires=1), interface="torch")(circuit)
    for seed in (0, 7):
        torch.manual_seed(seed)
        reference = qml.qnn.TorchLayer(qnode, {"scaling": SHAPE, "weights": SHAPE})
        torch.manual_seed(seed)
        ours = VQC()
        assert torch.equal(ours.scaling, reference.qnode_weights["scaling"])
        assert torch.equal(ours.weights, reference.qnode_weights["weights"])


def test_unknown_scaling_init_is_a_config_error_naming_the_choices():
    with pytest.raises(ConfigError, match="scaling_init 'zeros': choose one of uniform, ones"):
        VQC(scaling_init="zeros")


def test_layer_backends_agree_and_train():
    torch.manual_seed(1)
    layer = VQC(backend="torch")
    reference = VQC(backend="pennylane")
    reference.load_state_dict(layer.state_dict())
    x = torch.rand(3, 8)
    out = layer(x)
    assert out.shape == (3, 8) and out.dtype == torch.float32
    torch.testing.assert_close(out, reference(x), rtol=0, atol=1e-5)
    out.sum().backward()
    assert layer.weights.grad is not None and float(layer.weights.grad.abs().sum()) > 0


def test_unknown_backend_is_a_config_error_naming_the_choices():
    with pytest.raises(ConfigError, match="torch, pennylane"):
        VQC(backend="qiskit")
    assert BACKENDS == ("torch", "pennylane")


def test_a_first_call_in_inference_mode_does_not_break_training():
    """The simulator caches its Z-sign table; one built under inference_mode must still serve autograd."""
    x, scaling, weights = random_case(3, 11)
    vqc._z_signs.cache_clear()
    with torch.inference_mode():
        expval_z(x, scaling, weights)
    leaf = weights.clone().requires_grad_()
    expval_z(x, scaling, leaf).sum().backward()
    assert leaf.grad is not None and bool(leaf.grad.abs().sum() > 0)
