"""The stacked Linear layers' native kernels give torch's bits (``baddbmm`` and its two gradient
``bmm`` under the numeric pins) at the shapes the networks train with, on both builds; a shape where
they differ, the switch and a missing compiler leave torch's products, with the same numbers."""

from __future__ import annotations

import logging

import pytest
import torch

from qspirl.agents import linear_native, native
from qspirl.agents.linear_native import OPERATIONS, Kernels
from qspirl.agents.native import KernelBuildError
from qspirl.agents.stacked import StackedNetwork

from .native_support import needs_compiler
from .test_stacked import RUNS, networks, stacked_q, states

#: (inner k, width n) of every agent's Linear layers: 29 → h → h → 5 (MLP, SNN, h = 30), 29 → h → q and
#: q → h → 5 (QMLP, QSNN, h = 35, q = 8).
LAYERS = [(29, 30), (30, 30), (30, 5), (29, 35), (35, 8), (8, 35), (35, 5)]
#: Rows of an update's products: a batch of 128 states, times T = 5, 10 and 30 steps for the spiking ones.
ROWS = [128, 640, 1280, 3840]


@pytest.fixture
def fresh_kernels():
    """Forget the process's loaded kernels and checks before and after (the tests change what loading finds)."""
    linear_native.load.cache_clear()
    linear_native.agrees.cache_clear()
    yield
    linear_native.load.cache_clear()
    linear_native.agrees.cache_clear()


def same_bits(a: torch.Tensor, b: torch.Tensor) -> bool:
    """Equal values and equal signs of zero."""
    return torch.equal(a, b) and torch.equal(torch.signbit(a), torch.signbit(b))


def operands(operation: str, rows: int, inner: int, width: int, seed: int) -> tuple[torch.Tensor, ...]:
    """Inputs of ``operation`` for a bundle of three runs, as training meets them: spikes (0/1) into the
    first layer, a sparse gradient (one action's error per row) out of the head."""
    generator = torch.Generator().manual_seed(seed)
    x = (torch.rand(3, rows, inner, generator=generator) < 0.3).float()
    weight = torch.randn(3, width, inner, generator=generator) / inner**0.5
    grad = torch.randn(3, rows, width, generator=generator) * (torch.rand(3, rows, width, generator=generator) < 0.4)
    if operation == "forward":
        return x, weight, torch.randn(3, width, generator=generator)
    return (grad, weight) if operation == "input_grad" else (x, grad)


@needs_compiler
@pytest.mark.parametrize("operation", OPERATIONS)
@pytest.mark.parametrize("rows", ROWS)
@pytest.mark.parametrize(("inner", "width"), LAYERS)
def test_the_kernels_give_torchs_bits_where_their_check_passes(operation, rows, inner, width):
    kernels = linear_native.load()
    inputs = operands(operation, rows, inner, width, seed=rows + inner + width)
    want = linear_native.torch_product(operation, *inputs)
    if linear_native.agrees(operation, rows, inner, width):
        assert same_bits(getattr(kernels, operation)(*inputs), want)


@needs_compiler
@pytest.mark.parametrize("rows", ROWS)
def test_the_products_of_every_layer_run_on_the_kernels_but_the_heads_weight_gradient(rows):
    # What the speed rests on; the head's weight gradient (width 5) is summed otherwise by MKL.
    for inner, width in LAYERS:
        for operation in OPERATIONS:
            expected = not (operation == "weight_grad" and width == 5)
            assert linear_native.agrees(operation, rows, inner, width) is expected, (operation, inner, width)


@needs_compiler
def test_a_shape_where_the_kernels_differ_keeps_torch():
    # The head's weight gradient (width 5): MKL sums it otherwise.
    assert not linear_native.agrees("weight_grad", 1280, 30, 5)
    assert linear_native.kernels_for("weight_grad", *operands("weight_grad", 1280, 30, 5, seed=0)) is None
    assert linear_native.kernels_for("weight_grad", *operands("weight_grad", 1280, 30, 30, seed=0)) is not None


@needs_compiler
def test_few_rows_and_other_layouts_keep_torch():
    # One state at T = 10: MKL sums the last two of ten rows otherwise; a transposed operand has its own order.
    assert not linear_native.agrees("forward", 10, 29, 30)
    assert linear_native.kernels_for("forward", *operands("forward", 10, 29, 30, seed=0)) is None
    with pytest.raises(ValueError, match="multiples of 8"):
        linear_native.load().forward(*operands("forward", 10, 29, 30, seed=0))
    x, weight, bias = operands("forward", 1280, 29, 30, seed=0)
    assert linear_native.kernels_for("forward", x, weight, bias) is not None
    assert linear_native.kernels_for("forward", x.transpose(1, 2).contiguous().transpose(1, 2), weight, bias) is None


@needs_compiler
@pytest.mark.parametrize(
    ("agent", "batch"), [("mlp", 128), ("snn", 128), ("snn", 8), ("qmlp", 128), ("qsnn", 128), ("qsnn", 8)]
)
def test_a_stack_gives_the_same_bits_and_gradients_on_either_path(agent, batch, monkeypatch, one_thread):
    monkeypatch.setattr(linear_native, "MIN_WORK", 0)  # these small stacks through the kernels too
    calls = []
    for operation in OPERATIONS:
        kernel = getattr(Kernels, operation)
        monkeypatch.setattr(Kernels, operation, lambda self, *a, _k=kernel: calls.append(len(a[0])) or _k(self, *a))
    results = []
    for path in ("torch", "native"):
        monkeypatch.setenv(linear_native.SWITCH, path)
        stack = StackedNetwork(networks(agent, RUNS[agent]))
        params = stack.initial_parameters()
        q = stacked_q(stack, params, [states(batch, seed) for seed in range(3)], seeds=[5, 6, 7])
        (q.square() * torch.linspace(-1, 1, 5)).sum().backward()
        results.append([q.detach(), *(p.grad for p in params)])
    assert 3 in calls  # the kernels ran the three runs' products (their checks take two runs)
    assert all(same_bits(a, b) for a, b in zip(*results, strict=True))


def test_small_stacks_and_greedy_actions_keep_torch():
    assert linear_native.worth(torch.zeros(16, 128, 29))
    assert not linear_native.worth(torch.zeros(1, 128, 29))  # a single run's batch: too little work
    assert not linear_native.worth(torch.zeros(64, 10, 29))  # greedy actions at T = 10
    assert not linear_native.worth(torch.zeros(16, 128, 29, dtype=torch.float64))


@needs_compiler
@pytest.mark.skipif(not native.cpu_has("avx2"), reason="this CPU has no AVX2")
def test_the_baseline_build_gives_the_bits_of_the_avx2_build(tmp_path):
    baseline, avx2 = (
        Kernels(linear_native.build(tmp_path, avx2=False)),
        Kernels(linear_native.build(tmp_path, avx2=True)),
    )
    for operation in OPERATIONS:
        inputs = operands(operation, 1280, 29, 30, seed=1)
        assert same_bits(getattr(baseline, operation)(*inputs), getattr(avx2, operation)(*inputs)), operation


def test_without_a_compiler_torch_runs_with_a_warning(tmp_path, monkeypatch, caplog, fresh_kernels):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv(native.CACHE_VARIABLE, str(tmp_path / "cache"))
    with pytest.raises(KernelBuildError, match="does not run"):
        linear_native.build()
    with caplog.at_level(logging.WARNING, logger="qspirl.agents.linear_native"):
        assert linear_native.kernels_for("forward", *operands("forward", 1280, 29, 30, seed=0)) is None
    assert "torch" in caplog.text and "no-such-cc" in caplog.text and linear_native.SWITCH in caplog.text


@needs_compiler
def test_kernels_that_differ_from_torch_are_not_used(monkeypatch, fresh_kernels):
    def perturbed(self, x, weight, bias):
        return torch.zeros(x.shape[0], x.shape[1], weight.shape[1])

    monkeypatch.setattr(Kernels, "forward", perturbed)
    assert linear_native.kernels_for("forward", *operands("forward", 1280, 29, 30, seed=0)) is None
    assert linear_native.kernels_for("input_grad", *operands("input_grad", 1280, 29, 30, seed=0)) is not None


def test_the_switch_and_the_inputs_they_do_not_take_select_torch(monkeypatch):
    x = torch.zeros(2, 8, 4)
    assert Kernels.takes(x)
    assert not Kernels.takes(x.double())
    monkeypatch.setenv(linear_native.SWITCH, "torch")
    assert linear_native.kernels_for("forward", *operands("forward", 1280, 29, 30, seed=0)) is None
