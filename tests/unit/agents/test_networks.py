"""Tests of the Q-networks (paper §III-B): parameter counts, config validation, spiking dynamics,
the firing-at-initialisation guarantee over the paper's whole grid, determinism and gradients.

The ``norse`` neuron is checked against Norse 1.1.0's own ``LIFCell`` (the ``[reference]`` extra;
skipped without it) and against a float64 step-by-step implementation, with autograd, of the
equations of Norse's ``lif_feed_forward_step``: i ← i + I; v_d = v + dt/τ_mem·((0 − v) + i);
i ← i − dt/τ_syn·i; z = SuperSpike(v_d − θ); v ← (1 − z)·v_d, the reset not detached (spikes and
gradients; with ``norse_reset: detached`` against the same equations with z detached in the reset).
snnTorch reproduces its spikes when set to
``Synaptic(alpha=1−b, beta=1−a, reset_mechanism="zero", reset_delay=False)`` and driven by a·I
(with its default ``reset_delay=True`` it zeroes the whole membrane one step after a spike, so a
neuron cannot spike twice in a row, whereas Norse's restarts from the new current a·j at once);
with its fast sigmoid at slope 1 (SuperSpike's 1/(|x| + 1)²) its gradients equal ours as well (to
float32 rounding),
its immediate reset passing gradient through the spike as Norse's does.
"""

import copy
import functools
import itertools
import math
import pickle

import pytest
import snntorch as snn
import torch
from snntorch import surrogate

from qspirl.agents import encoding, hparams, spiking
from qspirl.agents import networks as models
from qspirl.env.state import one_hot_table

#: The paper's grid for the spiking agents (paper §III-C): 3 · 5 · 4 · 3 · 3 = 540 configs.
GRID = list(
    itertools.product(
        [20.0, 100.0, 200.0], [5, 10, 15, 20, 30], [0.01, 0.05, 0.1, 0.2], [0.01, 0.02, 0.04], [0.005, 0.01, 0.02]
    )
)
KEYS = ("f_max", "num_steps", "dt", "tau_mem", "tau_syn")


def states(n: int, seed: int = 0) -> torch.Tensor:
    """n distinct random rows of the one-hot table."""
    rows = torch.randperm(2560, generator=torch.Generator().manual_seed(seed))[:n]
    return torch.tensor(one_hot_table()[rows.numpy()])


def gen(seed: int) -> torch.Generator:
    """A fresh CPU generator."""
    return torch.Generator().manual_seed(seed)


# ---------------------------------------------------------------------------------------------
# Parameter counts
# ---------------------------------------------------------------------------------------------

MLP_COUNT = (29 * 30 + 30) + (30 * 30 + 30) + (30 * 5 + 5)  # 900 + 930 + 155
QUANTUM_COUNT = (29 * 35 + 35) + (35 * 8 + 8) + 2 * 3 * 8 * 3 + (8 * 35 + 35) + (35 * 5 + 5)  # 1050+288+144+315+180


def test_hand_counts_are_the_papers():
    assert MLP_COUNT == 1985
    assert QUANTUM_COUNT == 1977


@pytest.mark.parametrize("activation", ["relu", "tanh", "sigmoid"])
def test_mlp_count(activation):
    assert models.count_parameters(models.build_network("mlp", {"activation": activation})) == 1985


@pytest.mark.parametrize("backend", ["torch", "pennylane"])
@pytest.mark.parametrize("activation", ["relu", "tanh", "sigmoid"])
def test_qmlp_count(activation, backend):
    net = models.build_network("qmlp", {"activation": activation, "quantum_backend": backend})
    assert models.count_parameters(net) == 1977
    assert models.count_parameters(net.vqc) == 144


@pytest.mark.parametrize("config", [GRID[0], GRID[-1], (100.0, 10, 0.2, 0.02, 0.01)])
def test_snn_count(config):
    assert models.count_parameters(models.build_network("snn", dict(zip(KEYS, config, strict=False)))) == 1985


@pytest.mark.parametrize("backend", ["torch", "pennylane"])
@pytest.mark.parametrize("config", [GRID[0], GRID[-1]])
def test_qsnn_count(config, backend):
    net = models.build_network("qsnn", {**dict(zip(KEYS, config, strict=False)), "quantum_backend": backend})
    assert models.count_parameters(net) == 1977
    assert models.count_parameters(net.vqc) == 144


def test_parameter_counts_table_and_rng_untouched():
    state = torch.random.get_rng_state()
    assert models.parameter_counts() == {"qtable": 12800, "mlp": 1985, "snn": 1985, "qmlp": 1977, "qsnn": 1977}
    assert torch.equal(torch.random.get_rng_state(), state)


def test_count_parameters_skips_frozen():
    net = models.build_network("mlp", {})
    net.layers[0].weight.requires_grad_(False)
    assert models.count_parameters(net) == 1985 - 29 * 30


# ---------------------------------------------------------------------------------------------
# Hyperparameters and the factory
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# The interface
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("agent", hparams.NETWORK_AGENTS)
def test_interface(agent):
    net = models.build_network(agent, {})
    assert isinstance(net, models.QNetwork)
    assert net.agent == agent
    assert isinstance(net.hparams, hparams.PARAMS[agent])
    assert net.is_spiking == (agent in ("snn", "qsnn"))
    q = net(states(9), gen(0))
    assert q.shape == (9, 5) and q.dtype == torch.float32 and torch.isfinite(q).all()


@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_spiking_needs_a_generator(agent):
    net = models.build_network(agent, {})
    with pytest.raises(ValueError, match="explicit torch.Generator"):
        net(states(2))
    with pytest.raises(ValueError, match="explicit torch.Generator"):
        net.spike_rates(states(2), None)


@pytest.mark.parametrize("agent", ["mlp", "qmlp"])
def test_dense_ignore_the_generator(agent):
    net = models.build_network(agent, {})
    x = states(5)
    assert torch.equal(net(x), net(x, gen(3)))


@pytest.mark.parametrize("agent", hparams.NETWORK_AGENTS)
def test_bad_states_are_refused(agent):
    net = models.build_network(agent, {})
    for bad in (torch.ones(3, 28), torch.ones(29), torch.ones(3, 29, dtype=torch.int64)):
        with pytest.raises(ValueError, match=r"shape \(batch, 29\)"):
            net(bad, gen(0))


@pytest.mark.parametrize("agent, widths", [("snn", (30, 30)), ("qsnn", (35, 8))])
def test_spike_rates(agent, widths):
    net = models.build_network(agent, {"num_steps": 7, "dt": 0.05})
    x = states(11)
    rates = net.spike_rates(x, gen(4))
    assert [r.shape for r in rates] == [(11, w) for w in widths]
    for r in rates:
        assert torch.all((r >= 0) & (r <= 1))
        assert torch.allclose(r * 7, (r * 7).round(), atol=1e-5)  # counts over 7 steps
    assert torch.equal(net(x, gen(4)), net.readout(rates[-1]))


@pytest.mark.parametrize("neuron", hparams.NEURONS)
@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_forward_is_forward_spikes_of_encode(agent, neuron):
    """forward(x, g) = forward_spikes(encode(x, g)), bit for bit, and both equal the stack run by hand
    on poisson_encode's draw; stored spikes may be bool or uint8."""
    torch.manual_seed(3)
    net = models.build_network(agent, {"f_max": 20.0, "dt": 0.05, "neuron": neuron})
    hp, x = net.hparams, states(16)
    spikes = net.encode(x, gen(7))
    assert torch.equal(spikes, encoding.poisson_encode(x, hp.f_max, hp.dt, hp.num_steps, gen(7)))
    assert spikes.shape == (10, 16, 29) and spikes.dtype == torch.float32
    by_hand = spikes
    for linear, layer in zip(net.stack.linears, net.stack.neurons, strict=True):
        by_hand = spiking.run_synaptic(layer, linear(by_hand)) if neuron == "exact" else layer(linear(by_hand))
    expected = net.readout(by_hand.mean(dim=0))
    q = net.forward_spikes(spikes)
    assert torch.equal(net(x, gen(7)), q) and torch.equal(q, expected)
    for stored in (spikes.bool(), spikes.to(torch.uint8)):
        assert torch.equal(net.forward_spikes(stored), q)
    rates = net.spike_rates(x, gen(7))
    assert torch.equal(rates[-1], by_hand.mean(dim=0))
    if agent == "qsnn":
        assert torch.equal(net.circuit_inputs(x, gen(7)), rates[-1])


@pytest.mark.parametrize("neuron", hparams.NEURONS)
@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_max_readout_is_the_maximum_over_steps_of_the_last_layer(agent, neuron):
    """``readout: max``: the last spiking layer's spikes reach the readout as their maximum over T
    (0 or 1 per neuron), the earlier layers' rates stay means; the same network's mean readout differs."""
    torch.manual_seed(5)
    hparams = {"num_steps": 10, "dt": 0.05, "neuron": neuron, "init": "firing"}
    net = models.build_network(agent, {**hparams, "readout": "max"})
    mean = models.build_network(agent, hparams)
    mean.load_state_dict(net.state_dict())
    x = states(32)
    spikes = net.encode(x, gen(3))
    by_hand = spikes
    for linear, layer in zip(net.stack.linears, net.stack.neurons, strict=True):
        by_hand = spiking.run_synaptic(layer, linear(by_hand)) if neuron == "exact" else layer(linear(by_hand))
    rates = net.spike_rates(x, gen(3))
    assert torch.equal(rates[-1], by_hand.amax(dim=0))
    assert set(rates[-1].unique().tolist()) == {0.0, 1.0}
    assert torch.equal(rates[0], mean.spike_rates(x, gen(3))[0])
    assert torch.equal(net.forward_spikes(spikes), net.readout(by_hand.amax(dim=0)))
    assert not torch.equal(net.forward_spikes(spikes), mean.forward_spikes(spikes))
    if agent == "qsnn":
        assert torch.equal(net.circuit_inputs(x, gen(3)), rates[-1])


def test_max_over_steps_gradient_by_hand():
    """The authors' fold m_t = max(m_{t−1}, s_t) from m_0 = 0 with torch.max, whose gradient a tie
    splits in halves: s = (1, 1, 0) gets (1/2, 1/2, 0); s = (0, 0, 0) gets (1/8, 1/4, 1/2)."""
    spikes = torch.tensor([[[1.0, 0.0]], [[1.0, 0.0]], [[0.0, 0.0]]], requires_grad=True)  # (T=3, B=1, n=2)
    result = models.max_over_steps(spikes)
    assert result.tolist() == [[1.0, 0.0]]
    result.sum().backward()
    assert spikes.grad[:, 0, 0].tolist() == [0.5, 0.5, 0.0]
    assert spikes.grad[:, 0, 1].tolist() == [0.125, 0.25, 0.5]


def test_forward_spikes_refuses_bad_shapes():
    net = models.build_network("snn", {"num_steps": 4})
    for bad in (torch.zeros(5, 2, 29), torch.zeros(4, 2, 28), torch.zeros(4, 29), [[0.0]]):
        with pytest.raises(ValueError, match=r"shape \(4, batch, 29\)"):
            net.forward_spikes(bad)


CASES_SYNAPTIC = [(0.0, 0.0, 3), (0.3, 0.6, 12), (math.exp(-0.5), math.exp(-0.25), 30), (math.exp(-10), 0.08, 20)]


def test_run_synaptic_equals_snntorch_synaptic_forward():
    """Same spikes as stepping the snnTorch module (which computes in float32); gradients equal up
    to float32 rounding, which the surrogate's slope amplifies near the threshold."""
    torch.manual_seed(0)
    for alpha, beta, steps in CASES_SYNAPTIC:
        neuron = snn.Synaptic(alpha=alpha, beta=beta, threshold=1.0, spike_grad=spiking.fast_sigmoid_spike)
        current = (torch.randn(steps, 7, 5) * 0.8 + 0.6).requires_grad_()
        weights = torch.randn(steps, 7, 5)
        syn, mem, reference = torch.zeros(7, 5), torch.zeros(7, 5), []
        for step in current:
            spike, syn, mem = neuron(step, syn, mem)
            reference.append(spike)
        reference = torch.stack(reference)
        (grad_reference,) = torch.autograd.grad((reference * weights).sum(), current)
        ours = spiking.run_synaptic(neuron, current)
        (grad_ours,) = torch.autograd.grad((ours * weights).sum(), current)
        assert torch.equal(ours, reference)
        assert 0 < ours.mean() < 1
        torch.testing.assert_close(grad_ours, grad_reference, rtol=0, atol=1e-4)
        assert grad_ours.abs().max() > 0


def test_run_synaptic_gradient_equals_autograd_through_the_recursion_in_float64():
    """The matmul form against autograd through the recursion as written, where the spike is
    H(u) with the fast-sigmoid gradient 1/(1 + k|u|)² (from its antiderivative u/(1 + k|u|))."""
    torch.manual_seed(1)
    k = spiking.SURROGATE_SLOPE
    for alpha, beta, steps in CASES_SYNAPTIC:
        neuron = snn.Synaptic(alpha=alpha, beta=beta, threshold=1.0, spike_grad=spiking.fast_sigmoid_spike)
        current = (torch.randn(steps, 7, 5, dtype=torch.float64) * 0.8 + 0.6).requires_grad_()
        weights = torch.randn(steps, 7, 5, dtype=torch.float64)
        a, b = float(neuron.alpha), float(neuron.beta)
        syn = mem = spike = torch.zeros(7, 5, dtype=torch.float64)
        reference = []
        for step in current:
            syn = a * syn + step
            mem = b * mem + syn - spike.detach()
            smooth = (mem - 1) / (1 + k * (mem - 1).abs())
            spike = (mem > 1).double() + (smooth - smooth.detach())
            reference.append(spike)
        reference = torch.stack(reference)
        (grad_reference,) = torch.autograd.grad((reference * weights).sum(), current)
        ours = spiking.run_synaptic(neuron, current)
        (grad_ours,) = torch.autograd.grad((ours * weights).sum(), current)
        assert ours.dtype == torch.float64 and torch.equal(ours, reference.detach())
        torch.testing.assert_close(grad_ours, grad_reference, rtol=0, atol=1e-12)


#: (τ_mem, τ_syn, T) from the paper's grid.
CASES_NORSE = list(itertools.product([0.01, 0.02, 0.04], [0.005, 0.01, 0.02], [5, 10, 20, 30]))


class SuperSpike(torch.autograd.Function):
    """H(x) = [x > 0] with the SuperSpike gradient 1/(|x| + 1)², as Norse 1.1.0 computes it."""

    @staticmethod
    def forward(ctx, x):
        ctx.save_for_backward(x)
        return (x > 0).to(x.dtype)

    @staticmethod
    def backward(ctx, grad):
        (x,) = ctx.saved_tensors
        return grad / (x.abs() + 1.0) ** 2


def norse_reference(current: torch.Tensor, tau_mem: float, tau_syn: float, detached: bool = False) -> torch.Tensor:
    """The equations of Norse 1.1.0's ``lif_feed_forward_step`` (dt = 1 ms, v_leak = v_reset = 0,
    θ = 1) step by step from rest, with autograd; ``detached`` takes z out of the reset's gradient."""
    dt, v_leak, v_th, v_reset = 0.001, 0.0, 1.0, 0.0
    v = i = torch.zeros_like(current[0])
    spikes = []
    for step in current:
        i = i + step
        v_decayed = v + dt / tau_mem * ((v_leak - v) + i)
        i = i - dt / tau_syn * i
        z = SuperSpike.apply(v_decayed - v_th)
        reset = z.detach() if detached else z
        v = (1 - reset) * v_decayed + reset * v_reset
        spikes.append(z)
    return torch.stack(spikes)


def norse_cell_run(current: torch.Tensor, tau_mem: float, tau_syn: float) -> torch.Tensor:
    """Norse 1.1.0's own ``LIFCell`` (its p with our τ's, dt = 1 ms) stepped over T from rest."""
    norse = pytest.importorskip(
        "norse.torch", reason="Norse is in the [reference] extra: pip install 'qspirl[reference]'"
    )
    constant = functools.partial(torch.tensor, dtype=current.dtype)
    p = norse.LIFParameters(
        tau_syn_inv=constant(1.0 / tau_syn),
        tau_mem_inv=constant(1.0 / tau_mem),
        v_leak=constant(0.0),
        v_th=constant(1.0),
        v_reset=constant(0.0),
    )
    cell, state, spikes = norse.LIFCell(p=p, dt=0.001), None, []
    for step in current:
        z, state = cell(step, state)
        spikes.append(z)
    return torch.stack(spikes)


def norse_current(tau_mem: float, tau_syn: float, steps: int, seed: int) -> torch.Tensor:
    """Random float64 currents (T, 7, 5) that bring the membrane near the threshold."""
    generator = gen(seed)
    noise = torch.randn(steps, 7, 5, generator=generator, dtype=torch.float64)
    return (noise + 1.0) / spiking.norse_gain(tau_mem, tau_syn, steps)


def check_norse_against(reference, neuron: spiking.NorseLIF, steps: int) -> None:
    """Spikes equal exactly; gradients to the current, and through a Linear to its weights, to 1e-10."""
    tau_mem, tau_syn = neuron.tau_mem, neuron.tau_syn
    current = norse_current(tau_mem, tau_syn, steps, seed=steps).requires_grad_()
    weights = torch.randn(steps, 7, 5, generator=gen(1), dtype=torch.float64)
    expected = reference(current)
    ours = neuron(current)
    assert ours.dtype == torch.float64 and torch.equal(ours, expected.detach())
    assert 0 < ours.mean() < 1 and ours[:-1].sum() > 0  # resets happen before the last step
    (grad_reference,) = torch.autograd.grad((expected * weights).sum(), current)
    (grad_ours,) = torch.autograd.grad((ours * weights).sum(), current)
    torch.testing.assert_close(grad_ours, grad_reference, rtol=0, atol=1e-10)
    assert grad_ours.abs().max() > 1e-3

    linear = torch.nn.Linear(9, 5, dtype=torch.float64)
    with torch.no_grad():
        linear.weight.mul_(3.0 / spiking.norse_gain(tau_mem, tau_syn, steps))
        linear.bias.fill_(0.5 / spiking.norse_gain(tau_mem, tau_syn, steps))
    inputs = torch.bernoulli(torch.full((steps, 7, 9), 0.5, dtype=torch.float64), generator=gen(2))
    grads = []
    for run in (neuron, reference):
        out = run(linear(inputs))
        grads.append(torch.autograd.grad((out * weights).sum(), (linear.weight, linear.bias)))
    for ours_grad, reference_grad in zip(*grads, strict=True):
        torch.testing.assert_close(ours_grad, reference_grad, rtol=0, atol=1e-10)
        assert ours_grad.abs().max() > 1e-3


@pytest.mark.parametrize("tau_mem, tau_syn, steps", CASES_NORSE)
def test_norse_equals_the_float64_equations(tau_mem, tau_syn, steps):
    """The default reset passes the surrogate gradient, as Norse's ``lif_feed_forward_step``."""
    reference = functools.partial(norse_reference, tau_mem=tau_mem, tau_syn=tau_syn)
    check_norse_against(reference, spiking.NorseLIF(tau_mem, tau_syn), steps)


@pytest.mark.parametrize("tau_mem, tau_syn, steps", CASES_NORSE)
def test_detached_norse_reset_equals_the_float64_equations_with_z_detached(tau_mem, tau_syn, steps):
    """``norse_reset: detached``: the same spikes, the gradient of the equations with z detached in the reset."""
    reference = functools.partial(norse_reference, tau_mem=tau_mem, tau_syn=tau_syn, detached=True)
    check_norse_against(reference, spiking.NorseLIF(tau_mem, tau_syn, "detached"), steps)


@pytest.mark.parametrize("tau_mem, tau_syn, steps", CASES_NORSE)
def test_norse_equals_norse_lifcell(tau_mem, tau_syn, steps):
    """Against Norse 1.1.0's ``LIFCell`` itself: spikes, input and weight gradients."""
    reference = functools.partial(norse_cell_run, tau_mem=tau_mem, tau_syn=tau_syn)
    check_norse_against(reference, spiking.NorseLIF(tau_mem, tau_syn), steps)


def test_the_two_resets_differ_in_gradient_only():
    """Same spikes; the detached reset's input gradient differs in every case of the grid."""
    for tau_mem, tau_syn, steps in CASES_NORSE:
        current = norse_current(tau_mem, tau_syn, steps, seed=steps).requires_grad_()
        weights = torch.randn(steps, 7, 5, generator=gen(1), dtype=torch.float64)
        outputs = [spiking.NorseLIF(tau_mem, tau_syn, reset)(current) for reset in hparams.NORSE_RESETS]
        assert torch.equal(*outputs)
        graph, detached = (torch.autograd.grad((out * weights).sum(), current)[0] for out in outputs)
        assert (graph - detached).abs().max() > 1e-3, (tau_mem, tau_syn, steps)


def test_unknown_norse_reset():
    with pytest.raises(ValueError, match="unknown Norse reset 'none': choose one of graph, detached"):
        spiking.NorseLIF(0.02, 0.01, "none")


def test_norse_float32_spikes_match_the_reference():
    """In float32 (as in training) the matmul form rounds differently from the float64 recursion, so a
    spike within rounding of the threshold may flip; measured: every spike of these cases agrees."""
    agree = total = 0
    for tau_mem, tau_syn, steps in CASES_NORSE:
        current = norse_current(tau_mem, tau_syn, steps, seed=steps)
        reference = norse_reference(current, tau_mem, tau_syn)
        ours = spiking.NorseLIF(tau_mem, tau_syn)(current.float())
        assert ours.dtype == torch.float32
        agree += int((ours.double() == reference).sum())
        total += reference.numel()
    assert agree / total > 0.999


@pytest.mark.parametrize("tau_mem, tau_syn, steps", CASES_NORSE[::5])
def test_norse_spikes_equal_snntorch_zero_reset_without_delay(tau_mem, tau_syn, steps):
    """snnTorch's Synaptic with α = 1 − b, β = 1 − a, reset to zero *without* its one-step delay, fed
    a·I, gives Norse's spikes: its syn is a·j and its membrane u, and its immediate reset multiplies
    the membrane by 1 − z. With the fast sigmoid of slope 1, SuperSpike's 1/(|x| + 1)², its gradients
    equal ours too, to float32 rounding: that reset is not detached either, as Norse's. snnTorch's default
    ``reset_delay=True`` gives other spikes (see the module docstring)."""
    a, b = 0.001 / tau_mem, 0.001 / tau_syn
    current = norse_current(tau_mem, tau_syn, steps, seed=steps).requires_grad_()
    weights = torch.randn(steps, 7, 5, generator=gen(1), dtype=torch.float64)
    ours = spiking.NorseLIF(tau_mem, tau_syn)(current)
    (grad_ours,) = torch.autograd.grad((ours * weights).sum(), current)
    for delay in (False, True):
        neuron = snn.Synaptic(
            alpha=torch.tensor(1 - b, dtype=torch.float64),
            beta=torch.tensor(1 - a, dtype=torch.float64),
            threshold=1.0,
            spike_grad=surrogate.fast_sigmoid(slope=1.0),
            reset_mechanism="zero",
            reset_delay=delay,
        )
        syn = mem = torch.zeros(7, 5, dtype=torch.float64)
        theirs = []
        for step in current:
            spike, syn, mem = neuron(a * step, syn, mem)
            theirs.append(spike)
        theirs = torch.stack(theirs).double()
        if delay:
            assert not torch.equal(theirs, ours)
        else:
            assert torch.equal(theirs, ours)
            (grad_theirs,) = torch.autograd.grad((theirs * weights).sum(), current)
            # to float32 rounding: snnTorch's FastSigmoid returns a float32 spike, so the gradient through it is rounded
            torch.testing.assert_close(grad_theirs, grad_ours, rtol=1e-5, atol=1e-7)


def test_decay_matrix_by_hand():
    d = spiking._decay_matrix(0.5, 3, torch.float64)
    assert d.tolist() == [[1.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.25, 0.5, 1.0]]
    tiny = spiking._decay_matrix(math.exp(-10), 12, torch.float32)
    assert tiny[8, 0] > 0 and tiny[9, 0] == 0  # e^{-90} is subnormal in float32: dropped


def test_synaptic_gain_by_hand():
    assert spiking.synaptic_gain(0.0, 0.0, 5) == 1.0
    assert spiking.synaptic_gain(0.5, 0.0, 2) == pytest.approx((1 + 1.5) / 2)  # syn 1, 1.5; mem = syn
    assert spiking.synaptic_gain(0.0, 0.5, 3) == pytest.approx((1 + 1.5 + 1.75) / 3)  # mem 1, 1.5, 1.75
    assert spiking.synaptic_gain(0.5, 0.5, 2000) == pytest.approx(1 / (0.5 * 0.5), rel=1e-2)  # steady state


def test_norse_gain_by_hand():
    # a = 1 ms / 10 ms = 0.1, b = 1 ms / 5 ms = 0.2. Step 1: i = 1, v = 0.1, i = 0.8.
    # Step 2: i = 1.8, v = 0.1 + 0.1·(1.8 − 0.1) = 0.27, i = 1.44. Step 3: i = 2.44, v = 0.27 + 0.1·2.17 = 0.487.
    assert spiking.norse_gain(0.01, 0.005, 1) == pytest.approx(0.1)
    assert spiking.norse_gain(0.01, 0.005, 2) == pytest.approx((0.1 + 0.27) / 2)
    assert spiking.norse_gain(0.01, 0.005, 3) == pytest.approx((0.1 + 0.27 + 0.487) / 3)
    assert spiking.norse_gain(0.01, 0.005, 50000) == pytest.approx(5.0, rel=1e-3)  # steady state v = j = 1/b


def test_init_centres_every_neuron_at_the_threshold():
    torch.manual_seed(0)
    linear = torch.nn.Linear(29, 35)
    rates = models.one_hot_input_rates(0.5)
    assert rates[:8].tolist() == pytest.approx([0.5 / 8] * 8) and rates[8:13].tolist() == pytest.approx([0.1] * 5)
    models.init_spiking_linear(linear, rates, gain=4.0)
    w, b = linear.weight.detach(), linear.bias.detach()
    assert torch.allclose(w.mean(dim=1), torch.zeros(35), atol=1e-6)
    assert torch.allclose(w @ rates + b, torch.full((35,), 0.25))  # mean current θ / G
    spread = (w.square() * rates * (1 - rates)).sum(dim=1).sqrt()
    assert torch.allclose(spread, torch.full((35,), 0.25))


def test_default_init_would_be_silent():
    """The motivation (paper §III-B): with PyTorch's default init the second spiking layer never fires."""
    torch.manual_seed(0)
    net = models.build_network("qsnn", {"neuron": "exact"})
    for linear in net.stack.linears:
        linear.reset_parameters()
    with torch.no_grad():
        assert net.spike_rates(states(64), gen(0))[-1].max() == 0


@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_torch_init_is_pytorch_default(agent):
    """``init: torch`` leaves the default nn.Linear draw; ``firing`` rescales that same draw."""
    torch.manual_seed(4)
    plain = models.build_network(agent, {"init": "torch"})
    torch.manual_seed(4)
    firing = models.build_network(agent, {"init": "firing"})
    torch.manual_seed(4)
    for linear, other in zip(plain.stack.linears, firing.stack.linears, strict=True):
        default = torch.nn.Linear(linear.in_features, linear.out_features)
        assert torch.equal(linear.weight, default.weight) and torch.equal(linear.bias, default.bias)
        centred = default.weight - default.weight.mean(dim=1, keepdim=True)
        scale = other.weight.norm(dim=1, keepdim=True) / centred.norm(dim=1, keepdim=True)
        torch.testing.assert_close(other.weight, centred * scale)  # a positive rescaling of each centred row


def test_torch_init_under_norse_is_mostly_silent(one_thread):
    """What the authors' setting (Norse neuron, PyTorch's default init) does at init, measured over the
    540 configs: at Norse's 1 ms step a default Linear seldom drives the membrane to the threshold
    within T ≤ 30 steps, so the second spiking layer of the QSNN is silent for every config with
    T ≤ 10 and in 457 of the 540 configs, and no layer's mean rate exceeds 0.1 in any config."""
    torch.manual_seed(0)
    x = states(64, seed=1)
    silent = {5: 0, 10: 0, 15: 0, 20: 0, 30: 0}
    for config in GRID:
        net = models.build_network("qsnn", {**dict(zip(KEYS, config, strict=False)), "init": "torch"})
        with torch.no_grad():
            rates = net.spike_rates(x, gen(0))
        assert all(r.mean() < 0.1 for r in rates), config
        silent[config[1]] += bool(rates[-1].max() == 0)
    assert silent[5] == silent[10] == 108  # all 108 configs with T = 5 and with T = 10
    assert 420 < sum(silent.values()) < 500


@pytest.mark.parametrize("neuron", hparams.NEURONS)
@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_every_spiking_layer_fires_for_every_grid_config(agent, neuron, one_thread):
    """All 540 configs: every layer and neuron fires at a moderate, state-dependent rate at init."""
    torch.manual_seed(123)
    x = states(64, seed=1)
    twice = torch.cat([x, x])  # two Poisson realisations of the same 64 states in one pass
    for config in GRID:
        net = models.build_network(agent, {**dict(zip(KEYS, config, strict=False)), "neuron": neuron, "init": "firing"})
        with torch.no_grad():
            rates = net.spike_rates(twice, gen(5))
            q = net.readout(rates[-1][:64])
        for layer, r in enumerate(rates):
            where = f"{agent} {neuron} {dict(zip(KEYS, config, strict=False))} layer {layer}"
            assert 0.05 < r.mean() < 0.95, where
            per_neuron = r.mean(dim=0)
            assert torch.all((per_neuron > 0) & (per_neuron < 1)), where  # no dead or saturated neuron
            a, b = r[:64] - r[:64].mean(0), r[64:] - r[64:].mean(0)
            correlation = (a * b).mean(0) / (a.std(0, correction=0) * b.std(0, correction=0) + 1e-12)
            assert correlation.mean() > 0.1, where  # the rates follow the state, not only the noise
        assert q.std(dim=0).max() > 1e-3, f"{agent} {config}: Q-values do not depend on the state"


# ---------------------------------------------------------------------------------------------
# Determinism, gradients, copying
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("agent", hparams.NETWORK_AGENTS)
def test_same_seed_same_init(agent):
    torch.manual_seed(42)
    a = models.build_network(agent, {})
    torch.manual_seed(42)
    b = models.build_network(agent, {})
    torch.manual_seed(43)
    c = models.build_network(agent, {})
    pa, pb, pc = (dict(n.named_parameters()) for n in (a, b, c))
    assert all(torch.equal(pa[k], pb[k]) for k in pa)
    assert not all(torch.equal(pa[k], pc[k]) for k in pa)


@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_same_generator_seed_same_output(agent):
    net = models.build_network(agent, {"f_max": 20.0, "dt": 0.05, "init": "firing"})  # p = 0.63: noisy input
    x = states(16)
    state = torch.random.get_rng_state()
    assert torch.equal(net(x, gen(9)), net(x, gen(9)))
    assert not torch.equal(net(x, gen(9)), net(x, gen(10)))
    assert torch.equal(torch.random.get_rng_state(), state)  # forward draws only from the generator


@pytest.mark.parametrize(
    "agent, hparams",
    [
        ("mlp", {}),
        ("qmlp", {}),
        *(
            (a, {"num_steps": 5, "neuron": n, "init": "firing", "readout": r})
            for a in ("snn", "qsnn")
            for n in hparams.NEURONS
            for r in hparams.READOUTS
        ),
    ],
)
def test_gradients_reach_every_parameter(agent, hparams):
    torch.manual_seed(0)
    net = models.build_network(agent, hparams)
    q = net(states(64), gen(0))
    (q * torch.randn(64, 5)).sum().backward()
    for name, parameter in net.named_parameters():
        assert parameter.grad is not None and parameter.grad.abs().sum() > 0, name


@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_a_silent_start_still_trains_the_first_layer(agent):
    """With ``init: torch`` the default first layer may be silent (then the next Linear sees no spike and
    gets no gradient), but the surrogate gradient reaches the first Linear, so training can wake it."""
    torch.manual_seed(0)
    net = models.build_network(agent, {"num_steps": 5})
    with torch.no_grad():
        assert net.spike_rates(states(64), gen(0))[0].max() == 0
    (net(states(64), gen(0)) * torch.randn(64, 5)).sum().backward()
    assert net.stack.linears[0].weight.grad.abs().sum() > 0 and net.stack.linears[0].bias.grad.abs().sum() > 0


@pytest.mark.parametrize("agent", hparams.NETWORK_AGENTS)
def test_copy_pickle_and_state_dict(agent):
    torch.manual_seed(1)
    net = models.build_network(agent, {})
    x = states(8)
    net(x, gen(0)).sum().backward()  # a forward with a graph first, as in training
    target = copy.deepcopy(net)
    restored = pickle.loads(pickle.dumps(net))
    fresh = models.build_network(agent, net.hparams.to_dict())
    fresh.load_state_dict(net.state_dict())
    with torch.no_grad():
        expected = net(x, gen(0))
        for other in (target, restored, fresh):
            assert torch.equal(other(x, gen(0)), expected)


@pytest.mark.parametrize("agent", ["qmlp", "qsnn"])
def test_pennylane_backend_gives_the_same_q_values(agent):
    torch.manual_seed(2)
    fast = models.build_network(agent, {})
    reference = models.build_network(agent, {"quantum_backend": "pennylane"})
    reference.load_state_dict(fast.state_dict())
    x = states(3)
    with torch.no_grad():
        assert torch.allclose(reference(x, gen(0)), fast(x, gen(0)), atol=1e-5)
