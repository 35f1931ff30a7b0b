"""Training, Q-table conversion and greedy evaluation, end to end on small budgets."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from qspirl.agents.hparams import build_params
from qspirl.artefacts import parquet_meta
from qspirl.env.grid import EnvConfig
from qspirl.errors import ArtefactError, ConfigError
from qspirl.evaluation.evaluate import EPISODE_COLUMNS, evaluate_policy, evaluate_with
from qspirl.evaluation.metrics import summarize
from qspirl.training import trainer as train_module
from qspirl.training.config import TrainConfig
from qspirl.training.conversion import build_qtable
from qspirl.training.qtable import load_qtable, save_qtable
from qspirl.training.trainer import train

ENV20 = EnvConfig.for_size(20)
SHORT = TrainConfig(episodes=6, learning_starts=20, batch_size=16, target_sync=25, checkpoint_every=2)
HPARAMS = {
    "qtable": {},
    "mlp": {"activation": "relu"},
    "snn": {"f_max": 100, "num_steps": 5, "dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01},
    "qmlp": {"activation": "relu"},
    "qsnn": {"f_max": 100, "num_steps": 5, "dt": 0.1, "tau_mem": 0.04, "tau_syn": 0.01},
}


pytestmark = pytest.mark.usefixtures("one_thread")


def test_unknown_agent_is_named(tmp_path):
    with pytest.raises(ConfigError, match="agent 'qsnm' is unknown; choose one of qtable, mlp, snn, qmlp, qsnn"):
        train("qsnm", {}, ENV20, SHORT, 1, tmp_path)


@pytest.mark.parametrize("agent", list(HPARAMS))
def test_every_agent_trains_converts_and_evaluates(agent, tmp_path):
    model = train(agent, HPARAMS[agent], ENV20, SHORT, 1, tmp_path)
    log = pd.read_parquet(tmp_path / "train_log.parquet")
    assert list(log.columns) == list(train_module.LOG_COLUMNS) and len(log) == 6
    assert log["env_seed"].tolist() == list(range(6))
    assert log["outcome"].isin(["goal", "static", "dynamic", "out_of_bounds", "timeout"]).all()
    if agent != "qtable":
        assert log["mean_loss"].notna().any()  # the DQN update path ran
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["config"]["agent"] == agent and meta["seed"] == 1 and meta["versions"]["torch"]
    resolved = build_params(agent, HPARAMS[agent]).to_dict()
    assert parquet_meta(tmp_path / "train_log.parquet")["config"]["hparams"] == resolved
    assert not (tmp_path / "checkpoint.pt").exists()
    table = build_qtable(model, encoding_seed=0)
    assert table.shape == (2560, 5) and np.isfinite(table).all()
    save_qtable(tmp_path / "q.npz", table, {"encoding_seed": 0})
    loaded, loaded_meta = load_qtable(tmp_path / "q.npz")
    np.testing.assert_array_equal(loaded, table)
    assert loaded_meta == {"encoding_seed": 0}
    episodes = evaluate_policy(table, ENV20, [1000, 1001, 1002], protocols=("unmasked",))
    assert list(episodes.columns) == list(EPISODE_COLUMNS) and len(episodes) == 3
    assert summarize(episodes)["n_episodes"] == 3


def test_spiking_qtable_is_one_recorded_realisation(tmp_path):
    model = train("snn", {**HPARAMS["snn"], "dt": 0.01, "f_max": 20}, ENV20, SHORT, 1, tmp_path)
    np.testing.assert_array_equal(build_qtable(model, 7), build_qtable(model, 7))
    assert not np.array_equal(build_qtable(model, 7), build_qtable(model, 8))


@pytest.mark.parametrize("agent", ["mlp", "qsnn"])
def test_same_seed_same_model_bit_for_bit(agent, tmp_path):
    first = torch.load(train(agent, HPARAMS[agent], ENV20, SHORT, 1, tmp_path / "a"), weights_only=False)
    second = torch.load(train(agent, HPARAMS[agent], ENV20, SHORT, 1, tmp_path / "b"), weights_only=False)
    for key, value in first["state_dict"].items():
        assert torch.equal(value, second["state_dict"][key]), key
    other = torch.load(train(agent, HPARAMS[agent], ENV20, SHORT, 2, tmp_path / "c"), weights_only=False)
    assert any(not torch.equal(v, other["state_dict"][k]) for k, v in first["state_dict"].items())


@pytest.mark.parametrize("agent", ["qtable", "snn"])
def test_killed_run_resumes_to_the_same_model(agent, tmp_path, monkeypatch):
    config = TrainConfig(episodes=8, learning_starts=20, batch_size=16, target_sync=25, checkpoint_every=3)
    reference = torch.load(train(agent, HPARAMS[agent], ENV20, config, 1, tmp_path / "ref"), weights_only=False)

    real_step = train_module._step
    started = {"episodes": 0}

    def dies_in_episode_seven(members, *args, **kwargs):
        started["episodes"] += sum(run.state is None for run in members)
        if started["episodes"] == 7:
            raise KeyboardInterrupt
        return real_step(members, *args, **kwargs)

    monkeypatch.setattr(train_module, "_step", dies_in_episode_seven)
    with pytest.raises(KeyboardInterrupt):
        train(agent, HPARAMS[agent], ENV20, config, 1, tmp_path / "run")
    assert (tmp_path / "run" / "checkpoint.pt").exists() and not (tmp_path / "run" / "model.pt").exists()
    monkeypatch.setattr(train_module, "_step", real_step)
    resumed = torch.load(train(agent, HPARAMS[agent], ENV20, config, 1, tmp_path / "run"), weights_only=False)
    key = "table" if agent == "qtable" else "state_dict"
    expected, actual = reference[key], resumed[key]
    if agent == "qtable":
        assert torch.equal(expected, actual)
    else:
        assert all(torch.equal(v, actual[k]) for k, v in expected.items())
    ref_log = pd.read_parquet(tmp_path / "ref" / "train_log.parquet").drop(columns="wall_time")
    run_log = pd.read_parquet(tmp_path / "run" / "train_log.parquet").drop(columns="wall_time")
    pd.testing.assert_frame_equal(ref_log, run_log)


def test_checkpoint_of_another_configuration_is_refused(tmp_path, monkeypatch):
    config = TrainConfig(episodes=4, checkpoint_every=2)

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    real = train_module._write_outputs
    monkeypatch.setattr(train_module, "_write_outputs", interrupt)
    with pytest.raises(KeyboardInterrupt):
        train("qtable", {}, ENV20, config, 1, tmp_path)
    monkeypatch.setattr(train_module, "_write_outputs", real)
    with pytest.raises(ArtefactError, match="another configuration or bundle; delete it"):
        train("qtable", {}, ENV20, config, 2, tmp_path)


def test_a_run_records_every_hyperparameter_so_a_changed_default_cannot_reinterpret_it(tmp_path, monkeypatch):
    config = TrainConfig(episodes=2, checkpoint_every=1)
    explicit = torch.load(train("mlp", {"activation": "relu", "hidden": 30}, ENV20, config, 1, tmp_path / "a"),
                          weights_only=False)  # fmt: skip
    assert explicit["hparams"] == {"activation": "relu", "hidden": 30}

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    real = train_module._write_outputs
    monkeypatch.setattr(train_module, "_write_outputs", interrupt)
    with pytest.raises(KeyboardInterrupt):
        train("mlp", {}, ENV20, config, 1, tmp_path / "b")
    monkeypatch.setattr(train_module, "_write_outputs", real)
    # The same mapping under a version whose default hidden width is another: the checkpoint is refused.
    monkeypatch.setattr(train_module, "build_params", lambda agent, hparams: build_params(agent, {"hidden": 31}))
    with pytest.raises(ArtefactError, match="another configuration or bundle; delete it"):
        train("mlp", {}, ENV20, config, 1, tmp_path / "b")


def test_tabular_agent_and_mlp_learn(tmp_path):
    """On 20×20 both clearly beat a random policy on the validation seeds (a random policy gets 0), greedy
    over the valid actions (their exploration never tried the others)."""
    validation = range(1000, 1100)
    rng = np.random.default_rng(0)
    random_sr = summarize(evaluate_with(lambda s, valid: int(rng.integers(5)), ENV20, validation))["sr"]
    assert random_sr <= 0.05
    tabular = train("qtable", {}, ENV20, TrainConfig(), 1, tmp_path / "qtable")
    tabular_sr = summarize(evaluate_policy(build_qtable(tabular, 0), ENV20, validation, ("masked",)))["sr"]
    mlp = train("mlp", {"activation": "relu"}, ENV20, TrainConfig(episodes=400), 1, tmp_path / "mlp")
    mlp_sr = summarize(evaluate_policy(build_qtable(mlp, 0), ENV20, validation, ("masked",)))["sr"]
    assert tabular_sr >= random_sr + 0.5
    assert mlp_sr >= random_sr + 0.3
