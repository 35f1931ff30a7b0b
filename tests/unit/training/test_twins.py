"""Twin runs: configurations whose f_max·Δt is equal, or saturates the encoder, train the same
weights with neuron norse (and only then), and a twin written from its source is the run the twin
would have trained, its Q-table and validation episodes included."""

import numpy as np
import pandas as pd
import pytest
import torch

from qspirl.agents.encoding import poisson_encode, spike_probability
from qspirl.artefacts import parquet_meta, write_parquet
from qspirl.env.grid import EnvConfig
from qspirl.env.state import one_hot_table
from qspirl.errors import ArtefactError
from qspirl.evaluation.evaluate import evaluate_policy
from qspirl.training.bundles import RunSpec
from qspirl.training.config import TrainConfig
from qspirl.training.conversion import build_qtable
from qspirl.training.qtable import load_qtable, save_qtable
from qspirl.training.trainer import train_bundle
from qspirl.training.twins import (
    SATURATED_RATE,
    rate_key,
    training_key,
    twin_sources,
    write_twin,
    write_twin_episodes,
    write_twin_table,
)

ENV20 = EnvConfig.for_size(20)
SHORT = TrainConfig(episodes=4, learning_starts=20, batch_size=16, target_sync=25)
#: f_max·Δt = 1 both: 100 · 0.01 and 20 · 0.05 (the search grid's pairs); 5 for the third.
SOURCE = {"num_steps": 5, "f_max": 100, "dt": 0.01}
TWIN = {"num_steps": 5, "f_max": 20, "dt": 0.05}
OTHER = {"num_steps": 5, "f_max": 100, "dt": 0.05}

pytestmark = pytest.mark.usefixtures("one_thread")


def weights(out_dir):
    return torch.load(out_dir / "model.pt", weights_only=False)["state_dict"]


def log(out_dir):
    return pd.read_parquet(out_dir / "train_log.parquet").drop(columns="wall_time")


def test_the_training_key_merges_f_max_and_dt_into_their_product_for_the_norse_neuron_only():
    assert training_key("snn", SOURCE) == training_key("snn", TWIN) != training_key("snn", OTHER)
    assert training_key("qsnn", SOURCE) == training_key("qsnn", TWIN)
    exact = {"neuron": "exact"}
    assert training_key("snn", {**SOURCE, **exact}) != training_key("snn", {**TWIN, **exact})  # Δt sets its decays
    assert training_key("snn", SOURCE) != training_key("snn", {**TWIN, "tau_mem": 0.04})
    assert training_key("mlp", {"activation": "relu"}) != training_key("mlp", {"activation": "tanh"})


def test_rates_from_the_saturation_bound_on_make_the_encoder_spike_at_every_step():
    ones = torch.ones(1)
    assert spike_probability(ones, SATURATED_RATE, 1.0).item() == 1.0  # torch's own float32 expm1
    assert spike_probability(ones, 12.0, 1.0).item() < 1.0
    assert rate_key(100, 0.2) == rate_key(200, 0.2) == "saturated" != rate_key(100, 0.1) == 10.0
    assert training_key("snn", {"f_max": 100, "dt": 0.2}) == training_key("snn", {"f_max": 200, "dt": 0.2})
    states = torch.tensor(one_hot_table()[:64])
    for rate, always in ((20.0, True), (10.0, False)):
        spikes = poisson_encode(states, rate, 1.0, 2000, torch.Generator().manual_seed(0))
        assert torch.equal(spikes.amax(0), states)  # inactive channels never spike
        assert bool((spikes.sum(0) == 2000 * states).all()) is always  # p = 1 − e^(−10) misses some steps


def test_twin_sources_pair_each_twin_with_the_first_run_of_its_key_and_seed(tmp_path):
    runs = [RunSpec("snn", hp, seed, tmp_path / f"{name}{seed}") for seed in (1, 2)
            for name, hp in (("a", SOURCE), ("b", OTHER), ("c", TWIN))]  # fmt: skip
    assert twin_sources(runs) == {tmp_path / "c1": tmp_path / "a1", tmp_path / "c2": tmp_path / "a2"}


@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_twins_train_the_same_weights_and_a_written_twin_is_that_run(agent, tmp_path):
    hp = {"n_layers": 2} if agent == "qsnn" else {}
    source, twin, other = ({**hp, **values} for values in (SOURCE, TWIN, OTHER))
    train_bundle([RunSpec(agent, source, 1, tmp_path / "source"), RunSpec(agent, other, 1, tmp_path / "other")],
                 ENV20, SHORT)  # fmt: skip
    train_bundle([RunSpec(agent, twin, 1, tmp_path / "trained")], ENV20, SHORT)
    trained, source_weights = weights(tmp_path / "trained"), weights(tmp_path / "source")
    assert all(torch.equal(trained[name], value) for name, value in source_weights.items())
    assert not all(torch.equal(weights(tmp_path / "other")[name], value) for name, value in source_weights.items())

    write_twin(tmp_path / "source", RunSpec(agent, twin, 1, tmp_path / "written"))
    written = torch.load(tmp_path / "written" / "model.pt", weights_only=False)
    reference = torch.load(tmp_path / "trained" / "model.pt", weights_only=False)
    assert all(torch.equal(written["state_dict"][name], value) for name, value in trained.items())
    assert written["hparams"] == reference["hparams"] and written["hparams"]["f_max"] == 20.0
    assert written["provenance"]["config"]["hparams"] == reference["provenance"]["config"]["hparams"]
    assert written["provenance"]["twin_of"] == str(tmp_path / "source")
    pd.testing.assert_frame_equal(log(tmp_path / "written"), log(tmp_path / "trained"))


def convert_and_validate(run, agent):
    """What run_qtable and validate write for ``run`` (encoding seed 3, two draws; five validation seeds)."""
    table = build_qtable(run / "model.pt", 3, agent, encoding_draws=2)
    save_qtable(run / "qtable.npz", table, {"config": {"model": str(run / "model.pt")}, "encoding_seed": 3})
    episodes = evaluate_policy(table, ENV20, range(1000, 1005))
    write_parquet(run / "val_episodes.parquet", episodes, {"config": {"table": str(run / "qtable.npz")}})
    return table, episodes


@pytest.mark.parametrize("agent", ["snn", "qsnn"])
def test_a_twins_q_table_and_validation_are_its_sources_and_so_are_copied(agent, tmp_path):
    hp = {"n_layers": 2} if agent == "qsnn" else {}
    source, twin = ({**hp, **values} for values in (SOURCE, TWIN))
    train_bundle([RunSpec(agent, source, 1, tmp_path / "source"), RunSpec(agent, twin, 1, tmp_path / "trained")],
                 ENV20, SHORT)  # fmt: skip
    converted, played = convert_and_validate(tmp_path / "source", agent)
    own_table, own_episodes = convert_and_validate(tmp_path / "trained", agent)  # the twin's own jobs
    assert np.array_equal(own_table, converted) and own_table.std() > 0
    pd.testing.assert_frame_equal(own_episodes, played, check_exact=True)

    written = tmp_path / "written"
    write_twin(tmp_path / "source", RunSpec(agent, twin, 1, written))
    write_twin_table(tmp_path / "source", written)
    write_twin_episodes(tmp_path / "source", written)
    table, meta = load_qtable(written / "qtable.npz")
    assert np.array_equal(table, own_table) and table.dtype == own_table.dtype
    assert meta["config"]["model"] == str(written / "model.pt") and meta["encoding_seed"] == 3
    assert meta["twin_of"] == str(tmp_path / "source")
    copied, own = (pd.read_parquet(run / "val_episodes.parquet") for run in (written, tmp_path / "trained"))
    pd.testing.assert_frame_equal(copied, own, check_exact=True)
    episodes_meta = parquet_meta(written / "val_episodes.parquet")
    assert episodes_meta["config"]["table"] == str(written / "qtable.npz")
    assert episodes_meta["twin_of"] == str(tmp_path / "source")


def test_a_q_table_is_copied_only_into_a_twin_written_from_its_source(tmp_path):
    train_bundle([RunSpec("snn", SOURCE, 1, tmp_path / "source"), RunSpec("snn", OTHER, 1, tmp_path / "other")],
                 ENV20, SHORT)  # fmt: skip
    convert_and_validate(tmp_path / "source", "snn")
    write_twin(tmp_path / "source", RunSpec("snn", TWIN, 1, tmp_path / "twin"))
    for target in (tmp_path / "other", tmp_path / "twin"):
        with pytest.raises(ArtefactError, match="is not a twin written from"):
            (write_twin_table if target.name == "other" else write_twin_episodes)(tmp_path / "other", target)
    assert not (tmp_path / "twin" / "qtable.npz").exists() and not (tmp_path / "other" / "qtable.npz").exists()


def test_saturated_rates_train_the_same_weights(tmp_path):
    runs = [RunSpec("snn", {"num_steps": 5, "f_max": f, "dt": 0.2}, 1, tmp_path / str(f)) for f in (100, 200)]
    train_bundle(runs, ENV20, SHORT)
    first, second = weights(tmp_path / "100"), weights(tmp_path / "200")
    assert all(torch.equal(second[name], value) for name, value in first.items())


def test_a_source_that_trains_otherwise_is_refused(tmp_path):
    train_bundle([RunSpec("snn", OTHER, 1, tmp_path / "other")], ENV20, SHORT)
    with pytest.raises(ArtefactError, match="does not train as"):
        write_twin(tmp_path / "other", RunSpec("snn", TWIN, 1, tmp_path / "twin"))
    with pytest.raises(ArtefactError, match="does not train as"):
        write_twin(tmp_path / "other", RunSpec("snn", OTHER, 2, tmp_path / "twin"))
    assert not (tmp_path / "twin").exists()
