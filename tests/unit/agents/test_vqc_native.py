"""The VQC's native kernels give its torch kernels' bits (state, gradients) on both builds, and every way
they cannot run falls back to the torch kernels with the same numbers."""

from __future__ import annotations

import logging

import pytest
import torch

from qspirl.agents import native, vqc, vqc_native
from qspirl.agents.native import KernelBuildError
from qspirl.agents.vqc_native import Kernels

from .native_support import needs_compiler

CASES = [(8, 3), (2, 1), (3, 2), (5, 2), (6, 3), (7, 1), (9, 2), (10, 2)]


@pytest.fixture
def fresh_kernels():
    """Forget the process's loaded kernels before and after (the tests change what loading finds)."""
    vqc_native.load.cache_clear()
    vqc._checked_kernels.cache_clear()
    yield
    vqc_native.load.cache_clear()
    vqc._checked_kernels.cache_clear()


def random_circuits(n_qubits: int, n_layers: int, batch: int, dtype: torch.dtype, seed: int = 0):
    """CRot angles (3, L·q, B) over several turns, and a gradient of the probabilities (2^q, B)."""
    generator = torch.Generator().manual_seed(seed)
    angles = torch.rand(3, n_layers * n_qubits, batch, generator=generator, dtype=dtype) * 12 - 6
    return angles, torch.randn(2**n_qubits, batch, generator=generator, dtype=dtype)


def probabilities_and_gradient(angles, grad_probs, n_qubits, n_layers, kernels: str, monkeypatch):
    """The circuit's probabilities and the angles' gradient with ``QSPIRL_VQC_KERNELS=kernels``."""
    monkeypatch.setenv(vqc_native.SWITCH, kernels)
    leaf = angles.clone().requires_grad_()
    probs = vqc._AdjointCircuit.apply(leaf, n_qubits, n_layers)
    probs.backward(grad_probs)
    return probs.detach(), leaf.grad


@needs_compiler
def test_the_native_kernels_run_in_this_test_session():
    # The PennyLane comparisons of test_vqc.py then check the native kernels too.
    assert vqc._checked_kernels() is not None


@needs_compiler
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize(("n_qubits", "n_layers"), CASES)
@pytest.mark.parametrize("batch", [16, 80, 640])
def test_native_kernels_give_the_torch_kernels_bits(n_qubits, n_layers, batch, dtype, monkeypatch):
    angles, grad_probs = random_circuits(n_qubits, n_layers, batch, dtype)
    torch_probs, torch_grad = probabilities_and_gradient(angles, grad_probs, n_qubits, n_layers, "torch", monkeypatch)
    native_probs, native_grad = probabilities_and_gradient(
        angles, grad_probs, n_qubits, n_layers, "native", monkeypatch
    )
    assert torch.equal(native_probs, torch_probs)
    assert torch.equal(native_grad, torch_grad)


@needs_compiler
def test_a_quantum_layer_trains_the_same_bits_on_either_kernels(monkeypatch):
    x = torch.randn(5, 128, 8, generator=torch.Generator().manual_seed(3))
    results = []
    for kernels in ("torch", "native"):
        monkeypatch.setenv(vqc_native.SWITCH, kernels)
        torch.manual_seed(0)
        layer = vqc.VQC()
        optimiser = torch.optim.Adam(layer.parameters(), lr=0.01)
        for batch in x:
            optimiser.zero_grad()
            layer(batch).square().sum().backward()
            optimiser.step()
        results.append([p.detach().clone() for p in layer.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*results, strict=True))


@needs_compiler
@pytest.mark.skipif(not native.cpu_has("avx2"), reason="this CPU has no AVX2")
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_the_baseline_build_gives_the_bits_of_the_avx2_build(tmp_path, dtype):
    # Built for the baseline x86-64 (SSE2), the kernels run the same operations on narrower vectors.
    baseline, avx2 = Kernels(vqc_native.build(tmp_path, avx2=False)), Kernels(vqc_native.build(tmp_path, avx2=True))
    angles, _ = random_circuits(8, 3, 80, dtype)
    matrices = vqc.rot_matrices(*angles)
    final = baseline.final_state(matrices, 8, 3, 2.0**-12)
    assert torch.equal(final, avx2.final_state(matrices, 8, 3, 2.0**-12))
    assert torch.equal(final, vqc._run_circuit_torch(matrices, 8, 3))
    mu = torch.randn(final.shape, dtype=final.dtype, generator=torch.Generator().manual_seed(1))
    products = baseline.gate_products(matrices, final, mu, 8, 3)
    assert torch.equal(products, avx2.gate_products(matrices, final, mu, 8, 3))
    assert torch.equal(products, vqc._gate_products_torch(matrices, final, mu.clone(), 8, 3))


@needs_compiler
def test_a_build_is_cached_by_its_sources_and_flags_and_leaves_no_partial_file(tmp_path):
    first = vqc_native.build(tmp_path, avx2=False)
    assert vqc_native.build(tmp_path, avx2=False) == first
    other = vqc_native.build(tmp_path, avx2=True)
    assert other != first
    assert sorted(path.name for path in tmp_path.iterdir()) == sorted([first.name, other.name])


def test_without_a_compiler_the_torch_kernels_run_with_a_warning(tmp_path, monkeypatch, caplog, fresh_kernels):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv(native.CACHE_VARIABLE, str(tmp_path / "cache"))
    with pytest.raises(KernelBuildError, match="does not run"):
        vqc_native.build()
    x = torch.randn(4, 8, dtype=torch.float64, generator=torch.Generator().manual_seed(2))
    weights = torch.rand(3, 8, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(3)) * 6
    with caplog.at_level(logging.WARNING, logger="qspirl.agents.vqc_native"):
        fallback = vqc.expval_z(x, torch.ones(3, 8, 3, dtype=torch.float64), weights)
    assert "torch kernels" in caplog.text and "no-such-cc" in caplog.text
    monkeypatch.setenv(vqc_native.SWITCH, "torch")
    assert torch.equal(fallback, vqc.expval_z(x, torch.ones(3, 8, 3, dtype=torch.float64), weights))


@needs_compiler
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_circuits_without_a_gradient_get_the_torch_kernels_signed_zeros(dtype, monkeypatch):
    # A circuit whose probabilities get no gradient (a zero column) has μ = 2 conj(ψ)·0 = ±0 throughout:
    # the planes the native kernels form μ on must give the complex product's zeros, signs included.
    angles, grad_probs = random_circuits(8, 3, 32, dtype)
    grad_probs[:, 16:] = 0
    grad_probs[:, 24:] = -0.0
    torch_grad = probabilities_and_gradient(angles, grad_probs, 8, 3, "torch", monkeypatch)[1]
    native_grad = probabilities_and_gradient(angles, grad_probs, 8, 3, "native", monkeypatch)[1]
    assert torch.equal(native_grad, torch_grad)
    assert torch.equal(native_grad.signbit(), torch_grad.signbit())
    assert not native_grad[..., 16:].any()


def test_the_switch_and_the_inputs_they_do_not_take_select_the_torch_kernels(monkeypatch):
    angles = random_circuits(8, 3, 32, torch.float32)[0]
    assert Kernels.takes(angles, 8) and Kernels.takes(vqc.rot_matrices(*angles), 8)
    assert not Kernels.takes(angles[..., :24], 8)  # a batch off the 16-lane grid
    assert not Kernels.takes(angles, 11)  # more qubits than the unrolled Walsh stages hold
    assert not Kernels.takes(angles.half(), 8)  # neither float32 nor float64
    monkeypatch.setenv(vqc_native.SWITCH, "torch")
    assert vqc._native(angles, 8) is None


@needs_compiler
def test_kernels_that_differ_from_the_torch_ones_are_refused(monkeypatch, caplog, fresh_kernels):
    def perturbed(self, matrices, n_qubits, n_layers, amplitude):
        return torch.zeros(2**n_qubits, matrices.shape[-1], dtype=matrices.dtype)

    monkeypatch.setattr(Kernels, "final_state", perturbed)
    with caplog.at_level(logging.WARNING, logger="qspirl.agents.vqc"):
        assert vqc._checked_kernels() is None
    assert "differ from its torch kernels" in caplog.text
