"""The Norse LIF layer's native kernels give its torch path's bits (membrane, spikes, gradients) on both
builds, and every way they cannot run falls back to the torch path with the same numbers."""

from __future__ import annotations

import logging

import pytest
import torch

from qspirl.agents import lif_native, native, spiking
from qspirl.agents.lif_native import Kernels
from qspirl.agents.native import KernelBuildError

from .native_support import needs_compiler


@pytest.fixture
def fresh_kernels():
    """Forget the process's loaded kernels before and after (the tests change what loading finds)."""
    lif_native.load.cache_clear()
    spiking._checked_lif_kernels.cache_clear()
    yield
    lif_native.load.cache_clear()
    spiking._checked_lif_kernels.cache_clear()


def random_layer(runs: int, steps: int, columns: int, dtype: torch.dtype, seed: int = 0):
    """A current (K, T, M) with exact and negative zeros, each run's drive kernel and leak, a gradient of
    the spikes with zeros (as a max readout passes), as the layers of a bundle see them."""
    generator = torch.Generator().manual_seed(seed)
    current = (torch.randn(runs, steps, columns, generator=generator, dtype=dtype) * 2 + 0.5).contiguous()
    current[0, 0, :3] = -0.0
    current[0, :, 3:5] = 0.0
    pairs = [spiking.norse_constants(0.01 * (r + 1), 0.005 * (r + 1), steps, dtype) for r in range(runs)]
    kernel = torch.stack([kernel for kernel, _ in pairs])
    leak = torch.stack([leak for _, leak in pairs]).view(runs, 1)
    grad_spikes = torch.randn(runs, steps, columns, generator=generator, dtype=dtype)
    grad_spikes[:, :, :4] = 0.0
    grad_spikes[0, :, 4:6] = -0.0
    return current, kernel, leak, grad_spikes


def same_bits(a: torch.Tensor, b: torch.Tensor) -> bool:
    """Equal values and equal signs of zero."""
    return torch.equal(a, b) and torch.equal(torch.signbit(a), torch.signbit(b))


@needs_compiler
def test_the_native_kernels_run_in_this_test_session():
    # test_networks.py's comparisons with Norse's LIFCell then check the native kernels too.
    assert spiking._checked_lif_kernels() is not None


@needs_compiler
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("steps", [1, 5, 10, 20, 33])
@pytest.mark.parametrize(("runs", "columns"), [(1, 64), (3, 100), (2, 8192)])
def test_native_kernels_give_the_torch_paths_bits(runs, steps, columns, dtype):
    kernels = lif_native.load()
    current, kernel, leak, grad_spikes = random_layer(runs, steps, columns, dtype)
    expected = spiking.norse_forward(current, kernel, leak)
    membrane, spikes = kernels.forward(current, kernel, leak)
    assert same_bits(membrane, expected[0]) and same_bits(spikes, expected[1])
    for reset_in_graph in (True, False):
        want = spiking.norse_backward(*expected, grad_spikes, kernel, leak, reset_in_graph)
        assert same_bits(kernels.backward(membrane, spikes, grad_spikes, kernel, leak, reset_in_graph), want)


@needs_compiler
@pytest.mark.parametrize("reset", ["graph", "detached"])
def test_a_spiking_layer_trains_the_same_bits_on_either_path(reset, monkeypatch):
    x = (torch.rand(4, 10, 32, 29, generator=torch.Generator().manual_seed(3)) < 0.3).float()
    results = []
    for path in ("torch", "native"):
        monkeypatch.setenv(lif_native.SWITCH, path)
        torch.manual_seed(0)
        linear, neurons = torch.nn.Linear(29, 64), spiking.NorseLIF(0.02, 0.01, reset)
        optimiser = torch.optim.Adam(linear.parameters(), lr=0.01)
        for spikes in x:
            optimiser.zero_grad()
            neurons(linear(spikes)).mean(dim=0).square().sum().backward()
            optimiser.step()
        results.append([p.detach().clone() for p in linear.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*results, strict=True))


@needs_compiler
@pytest.mark.skipif(not native.cpu_has("avx2", "fma"), reason="this CPU has no AVX2 and FMA")
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_the_baseline_build_gives_the_bits_of_the_avx2_build(tmp_path, dtype):
    # Built for the baseline x86-64 (SSE2), the fused multiply-adds are libm's fma: the same roundings.
    baseline, avx2 = Kernels(lif_native.build(tmp_path, avx2=False)), Kernels(lif_native.build(tmp_path, avx2=True))
    current, kernel, leak, grad_spikes = random_layer(3, 20, 200, dtype)
    forward = baseline.forward(current, kernel, leak)
    assert all(same_bits(a, b) for a, b in zip(forward, avx2.forward(current, kernel, leak), strict=True))
    backward = baseline.backward(*forward, grad_spikes, kernel, leak, True)
    assert same_bits(backward, avx2.backward(*forward, grad_spikes, kernel, leak, True))


def test_without_a_compiler_the_torch_path_runs_with_a_warning(tmp_path, monkeypatch, caplog, fresh_kernels):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv(native.CACHE_VARIABLE, str(tmp_path / "cache"))
    with pytest.raises(KernelBuildError, match="does not run"):
        lif_native.build()
    current = torch.randn(10, 4, 16, generator=torch.Generator().manual_seed(2))
    with caplog.at_level(logging.WARNING, logger="qspirl.agents.lif_native"):
        fallback = spiking.NorseLIF(0.02, 0.01)(current)
    assert "torch" in caplog.text and "no-such-cc" in caplog.text and lif_native.SWITCH in caplog.text
    monkeypatch.setenv(lif_native.SWITCH, "torch")
    assert torch.equal(fallback, spiking.NorseLIF(0.02, 0.01)(current))


@needs_compiler
@pytest.mark.parametrize(("opt_out", "cause"), [("", "a compiler that"), ("1", "QSPIRL_NATIVE_NUMERICS=1 is set")])
def test_kernels_that_differ_from_the_torch_path_are_refused_with_the_likely_cause(
    monkeypatch, caplog, fresh_kernels, opt_out, cause
):
    def perturbed(self, current, kernel, leak):
        return torch.zeros_like(current), torch.zeros_like(current)

    monkeypatch.setattr(Kernels, "forward", perturbed)
    monkeypatch.setenv("QSPIRL_NATIVE_NUMERICS", opt_out)
    with caplog.at_level(logging.WARNING, logger="qspirl.agents.spiking"):
        assert spiking._checked_lif_kernels() is None
    assert (
        "differ from the torch path" in caplog.text and cause in caplog.text and "using the torch path" in caplog.text
    )


def test_the_switch_and_the_inputs_they_do_not_take_select_the_torch_path(monkeypatch):
    current = torch.zeros(2, 5, 16)
    assert Kernels.takes(current)
    assert not Kernels.takes(current.half())
    assert not Kernels.takes(current[0])  # not a stack of runs
    monkeypatch.setenv(lif_native.SWITCH, "torch")
    assert spiking._native_lif(current) is None
