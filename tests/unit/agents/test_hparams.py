"""The agents' hyperparameters (paper §III-C): defaults, coercion, choices and the errors that name a bad one."""

import itertools
import math

import pytest
import snntorch as snn
import torch

from qspirl.agents import hparams, spiking
from qspirl.agents import networks as models
from qspirl.constants import AGENTS
from qspirl.errors import ConfigError


def test_defaults():
    assert hparams.build_params("mlp") == hparams.DenseParams(activation="relu", hidden=30)
    snn_params = hparams.build_params("snn", {})
    assert (snn_params.f_max, snn_params.num_steps, snn_params.dt) == (100.0, 10, 0.2)
    assert (snn_params.tau_mem, snn_params.tau_syn, snn_params.hidden) == (0.02, 0.01, 30)
    qsnn = hparams.build_params("qsnn")
    assert (qsnn.hidden, qsnn.quantum_backend, qsnn.n_qubits, qsnn.n_layers) == (35, "torch", 8, 3)
    assert hparams.build_params("qmlp").hidden == 35
    assert hparams.build_params("qtable") == hparams.TableParams()
    assert AGENTS == ("qtable", "mlp", "snn", "qmlp", "qsnn")
    assert hparams.NETWORK_AGENTS == ("mlp", "snn", "qmlp", "qsnn")


def test_params_round_trip_and_coercion():
    params = hparams.build_params("qsnn", {"f_max": 20, "dt": 0.05, "num_steps": 5, "hidden": 12})
    assert params.f_max == 20.0 and isinstance(params.f_max, float)
    assert hparams.build_params("qsnn", params.to_dict()) == params
    keys = {"f_max", "num_steps", "dt", "tau_mem", "tau_syn", "hidden", "neuron", "norse_reset", "init", "readout"}
    keys |= {"quantum_backend", "n_qubits", "n_layers", "scaling_init"}
    assert set(params.to_dict()) == keys
    with pytest.raises(AttributeError):
        params.f_max = 1.0  # frozen


def test_decay_factors_by_hand():
    params = hparams.build_params("snn", {"dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01})
    assert params.beta == pytest.approx(math.exp(-10.0))
    assert params.alpha == pytest.approx(math.exp(-20.0))
    params = hparams.build_params("snn", {"dt": 0.01, "tau_mem": 0.04, "tau_syn": 0.02})
    assert (params.alpha, params.beta) == pytest.approx((math.exp(-0.5), math.exp(-0.25)))
    assert hparams.build_params("snn", {"f_max": 20.0, "dt": 0.05}).spike_probability == pytest.approx(
        1 - math.exp(-1.0)
    )
    net = models.build_network("snn", {"dt": 0.01, "tau_mem": 0.04, "tau_syn": 0.02, "neuron": "exact"})
    for neuron in net.stack.neurons:
        assert isinstance(neuron, snn.Synaptic)
        assert neuron.alpha.item() == pytest.approx(math.exp(-0.5))
        assert neuron.beta.item() == pytest.approx(math.exp(-0.25))
        assert neuron.threshold.item() == 1.0


def test_norse_neuron_ignores_the_encoder_step():
    """The default neuron integrates with Norse's 1 ms step whatever Δt: a = 1 ms/τ_mem, b = 1 ms/τ_syn."""
    for dt in (0.01, 0.2):
        net = models.build_network("qsnn", {"dt": dt, "tau_mem": 0.04, "tau_syn": 0.005})
        assert net.hparams.neuron == "norse" and net.hparams.init == "torch"
        assert (net.hparams.norse_reset, net.hparams.readout, net.hparams.scaling_init) == ("graph", "mean", "uniform")
        for neuron in net.stack.neurons:
            assert isinstance(neuron, spiking.NorseLIF)
            assert (neuron.mem_rate, neuron.syn_rate, neuron.reset) == (
                pytest.approx(0.025),
                pytest.approx(0.2),
                "graph",
            )
            assert list(neuron.parameters()) == [] and list(neuron.buffers()) == []


def test_unknown_agent():
    with pytest.raises(ConfigError, match="agent 'qsnm' is unknown; choose one of qtable, mlp, snn, qmlp, qsnn"):
        models.build_network("qsnm", {})
    with pytest.raises(ConfigError, match="is unknown"):
        hparams.build_params("SNN", {})


def test_qtable_has_no_network():
    with pytest.raises(ConfigError, match="not a network; build_network takes one of mlp, snn, qmlp, qsnn"):
        models.build_network("qtable", {})
    with pytest.raises(ConfigError, match=r"hparams of qtable: keys \['lr'\] are unknown; allowed: \[\]"):
        hparams.build_params("qtable", {"lr": 0.1})


@pytest.mark.parametrize(
    "agent, key",
    [("snn", "fmax"), ("mlp", "f_max"), ("snn", "activation"), ("snn", "quantum_backend"), ("qmlp", "tau_mem")],
)
def test_unknown_hyperparameter(agent, key):
    with pytest.raises(ConfigError, match=rf"hparams of {agent}: keys \['{key}'\] are unknown; allowed: "):
        models.build_network(agent, {key: 1})


def test_unknown_hyperparameter_lists_the_allowed_keys():
    with pytest.raises(ConfigError) as info:
        hparams.build_params("snn", {"fmax": 100})
    assert str(info.value).endswith(
        "allowed: ['dt', 'f_max', 'hidden', 'init', 'neuron', 'norse_reset', 'num_steps', 'readout', "
        "'tau_mem', 'tau_syn']"
    )


@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_neuron_and_init_choices(agent):
    with pytest.raises(ConfigError, match=f"neuron='bogus' is invalid for {agent}: choose one of norse, exact$"):
        hparams.build_params(agent, {"neuron": "bogus"})
    with pytest.raises(ConfigError, match=f"init='xavier' is invalid for {agent}: choose one of firing, torch$"):
        hparams.build_params(agent, {"init": "xavier"})
    for neuron, init, readout in itertools.product(hparams.NEURONS, hparams.INITS, hparams.READOUTS):
        net = models.build_network(agent, {"neuron": neuron, "init": init, "readout": readout})
        assert models.count_parameters(net) == {"snn": 1985, "qsnn": 1977}[agent]
    net = models.build_network(agent, {"norse_reset": "detached"})
    assert models.count_parameters(net) == {"snn": 1985, "qsnn": 1977}[agent]
    assert all(neuron.reset == "detached" for neuron in net.stack.neurons)
    with pytest.raises(ConfigError, match="norse_reset='detached' is invalid .*: it applies to neuron norse only"):
        hparams.build_params(agent, {"neuron": "exact", "norse_reset": "detached"})


@pytest.mark.parametrize("agent", ["qmlp", "qsnn"])
def test_scaling_init_choices_keep_the_parameter_count(agent):
    for scaling_init in hparams.SCALING_INITS:
        net = models.build_network(agent, {"scaling_init": scaling_init})
        assert models.count_parameters(net) == 1977
        assert torch.all(net.vqc.scaling == 1) == (scaling_init == "ones")


@pytest.mark.parametrize(
    "agent, key, value, message",
    [
        ("mlp", "activation", "gelu", "choose one of relu, tanh, sigmoid"),
        ("qmlp", "activation", "ReLU", "choose one of relu, tanh, sigmoid"),
        ("qmlp", "quantum_backend", "qiskit", "choose one of torch, pennylane"),
        ("qsnn", "quantum_backend", None, "choose one of torch, pennylane"),
        ("snn", "f_max", -20.0, "finite number > 0"),
        ("snn", "f_max", "100", "finite number > 0"),
        ("snn", "dt", 0.0, "finite number > 0"),
        ("qsnn", "tau_mem", math.inf, "finite number > 0"),
        ("qsnn", "tau_syn", True, "finite number > 0"),
        ("snn", "num_steps", 0, "integer >= 1"),
        ("snn", "num_steps", 10.0, "integer >= 1"),
        ("mlp", "hidden", 0, "integer >= 1"),
        ("qsnn", "n_qubits", 1, "integer >= 2"),
        ("snn", "neuron", "Norse", "choose one of norse, exact"),
        ("qsnn", "init", None, "choose one of firing, torch"),
        ("snn", "norse_reset", "none", "choose one of graph, detached"),
        ("qsnn", "readout", "last", "choose one of mean, max"),
        ("qsnn", "scaling_init", "zeros", "choose one of uniform, ones"),
        ("qmlp", "scaling_init", 1.0, "choose one of uniform, ones"),
    ],
)
def test_invalid_values(agent, key, value, message):
    with pytest.raises(ConfigError, match=f"hyperparameter {key}=.* is invalid for {agent}: .*{message}"):
        models.build_network(agent, {key: value})
