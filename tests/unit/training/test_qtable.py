"""The Q-table of a network (paper §III-D): encoding draws, the greedy policy, unreadable files."""

import numpy as np
import pytest
import torch

from qspirl.agents.networks import build_network
from qspirl.env import state as state_codec
from qspirl.errors import ArtefactError
from qspirl.training.conversion import build_qtable, table_from_network
from qspirl.training.qtable import greedy_policy, load_qtable, save_qtable

SNN = {"f_max": 100, "num_steps": 5, "dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01}
MLP = {"activation": "relu"}


def test_encoding_draws_average_successive_realisations_of_one_seeded_generator():
    """One draw is the one-realisation table bit for bit (the network on every one-hot state, one
    generator seeded by the encoding seed); ten are the mean of the ten single-draw tables that one
    generator draws in turn (the authors' ``load_from_model(num_samples=10)``); a dense network is
    queried once whatever the count. (The layers start firing, so that the draws differ.)"""
    torch.manual_seed(0)
    network = build_network("snn", {**SNN, "dt": 0.01, "f_max": 20, "init": "firing"}).eval()
    states = torch.from_numpy(np.array(state_codec.one_hot_table()))
    with torch.no_grad():
        generator = torch.Generator().manual_seed(7)
        singles = [network(states, generator=generator).double().numpy() for _ in range(10)]
    np.testing.assert_array_equal(table_from_network(network, 7), singles[0])
    np.testing.assert_array_equal(table_from_network(network, 7, encoding_draws=1), singles[0])
    averaged = table_from_network(network, 7, encoding_draws=10)
    np.testing.assert_allclose(averaged, np.mean(singles, axis=0), rtol=0, atol=1e-12)
    assert not np.array_equal(averaged, singles[0])
    dense = build_network("mlp", MLP).eval()
    np.testing.assert_array_equal(table_from_network(dense, 7, encoding_draws=10), table_from_network(dense, 7))
    with pytest.raises(ValueError, match="encoding_draws is 0; a Q-table needs at least one encoding draw"):
        table_from_network(network, 7, encoding_draws=0)


def test_corrupt_artefacts_raise_clear_errors(tmp_path):
    (tmp_path / "model.pt").write_bytes(b"not a model")
    with pytest.raises(ArtefactError, match="not a readable model"):
        build_qtable(tmp_path / "model.pt", 0)
    with pytest.raises(ArtefactError, match="missing: run the command that writes it"):
        build_qtable(tmp_path / "absent.pt", 0)
    (tmp_path / "q.npz").write_bytes(b"garbage")
    with pytest.raises(ArtefactError, match="not a readable Q-table"):
        load_qtable(tmp_path / "q.npz")
    with pytest.raises(ArtefactError, match="shape"):
        save_qtable(tmp_path / "bad.npz", np.zeros((3, 5)), {})


def test_greedy_policy_takes_the_first_index_on_ties():
    table = np.zeros((2560, 5))
    table[0, [1, 3]] = 1.0
    policy = greedy_policy(table)
    assert policy[0] == 1 and policy[1] == 0
