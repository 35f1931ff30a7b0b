"""The stacked networks of a training bundle: each run's Q-values and gradients equal its own
network's, and a run's numbers do not depend on which other runs share its stack."""

from __future__ import annotations

import pytest
import torch

from qspirl.agents.networks import build_network
from qspirl.agents.stacked import StackedNetwork
from qspirl.env.state import NUM_STATES, one_hot_table

#: Three runs per agent that may share a bundle (per-run settings differ where allowed).
RUNS = {
    "mlp": [{"activation": "relu"}, {"activation": "tanh"}, {"activation": "sigmoid"}],
    "qmlp": [
        {"activation": "relu", "n_layers": 2},
        {"activation": "tanh", "n_layers": 2},
        {"activation": "relu", "n_layers": 2},
    ],
    "snn": [
        {"num_steps": 5, "f_max": 100, "dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01},
        {"num_steps": 5, "f_max": 20, "dt": 0.05, "tau_mem": 0.04, "tau_syn": 0.005},
        {"num_steps": 5, "f_max": 100, "dt": 0.1, "tau_mem": 0.01, "tau_syn": 0.02},
    ],
    "qsnn": [
        {"num_steps": 5, "n_layers": 2, "tau_mem": 0.02},
        {"num_steps": 5, "n_layers": 2, "tau_mem": 0.04, "f_max": 20},
        {"num_steps": 5, "n_layers": 2, "tau_mem": 0.01},
    ],
}
EXACT = [{**hp, "neuron": "exact"} for hp in RUNS["snn"]]
MAX = [{**hp, "readout": "max"} for hp in RUNS["qsnn"]]


def networks(agent, hparams_list):
    built = []
    for seed, hparams in enumerate(hparams_list, start=1):
        torch.manual_seed(seed)
        built.append(build_network(agent, hparams))
    return built


def states(batch: int, seed: int) -> torch.Tensor:
    index = torch.randint(NUM_STATES, (batch,), generator=torch.Generator().manual_seed(seed))
    return torch.tensor(one_hot_table())[index]


def stacked_q(stack, params, x_per_run, seeds):
    x = torch.stack(x_per_run)
    generators = [torch.Generator().manual_seed(seed) for seed in seeds]
    return stack.forward(params, x, generators)


CASES = [
    ("mlp", RUNS["mlp"]),
    ("qmlp", RUNS["qmlp"]),
    ("snn", RUNS["snn"]),
    ("snn", EXACT),
    ("qsnn", RUNS["qsnn"]),
    ("qsnn", MAX),
]


@pytest.mark.parametrize(("agent", "hparams_list"), CASES)
def test_each_run_matches_its_own_network(agent, hparams_list, one_thread):
    nets = networks(agent, hparams_list)
    stack = StackedNetwork(nets)
    params = stack.initial_parameters()
    xs = [states(16, seed) for seed in range(3)]
    q = stacked_q(stack, params, xs, seeds=(7, 8, 9))
    q.square().sum().backward()
    for r, net in enumerate(nets):
        expected = net(xs[r], generator=torch.Generator().manual_seed(7 + r))
        torch.testing.assert_close(q[r], expected, rtol=1e-5, atol=1e-6)
        expected.square().sum().backward()
        for name, param in net.named_parameters():
            torch.testing.assert_close(params[stack.names.index(name)].grad[r], param.grad, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize(("agent", "hparams_list"), CASES)
@pytest.mark.parametrize("batch", [1, 128])
def test_a_runs_bits_do_not_depend_on_its_stack(agent, hparams_list, batch, one_thread):
    """Run 0 alone, and in the middle of three: the same Q-values and gradients, bit for bit."""
    alone_nets = networks(agent, hparams_list[:1])
    others = networks(agent, hparams_list)
    bundle_nets = [others[1], alone_nets[0], others[2]]
    results = []
    for nets, position in ((alone_nets, 0), (bundle_nets, 1)):
        stack = StackedNetwork(nets)
        params = stack.initial_parameters()
        seeds = [11 + i for i in range(len(nets))]
        seeds[position] = 5
        xs = [states(batch, 3 + i) for i in range(len(nets))]
        xs[position] = states(batch, 0)
        q = stacked_q(stack, params, xs, seeds)
        q.square().sum().backward()
        results.append((q[position].detach(), [p.grad[position] for p in params]))
    (q_alone, grads_alone), (q_bundle, grads_bundle) = results
    assert torch.equal(q_alone, q_bundle)
    for alone, bundled in zip(grads_alone, grads_bundle, strict=True):
        assert torch.equal(alone, bundled)
