"""Training, Q-table conversion and greedy evaluation, end to end on small budgets."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from qspirl import train as train_module
from qspirl.artefacts import parquet_meta
from qspirl.env import EnvConfig
from qspirl.errors import ArtefactError, ConfigError
from qspirl.evaluate import EPISODE_COLUMNS, evaluate_policy, evaluate_with
from qspirl.metrics import summarize
from qspirl.qtable import build_qtable, greedy_policy, load_qtable, save_qtable
from qspirl.train import ReplayBuffer, TrainConfig, boltzmann_action, train

ENV20 = EnvConfig.for_size(20)
SHORT = TrainConfig(episodes=6, learning_starts=20, batch_size=16, target_sync=25, checkpoint_every=2)
HPARAMS = {
    "qtable": {},
    "mlp": {"activation": "relu"},
    "snn": {"f_max": 100, "num_steps": 5, "dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01},
    "qmlp": {"activation": "relu"},
    "qsnn": {"f_max": 100, "num_steps": 5, "dt": 0.1, "tau_mem": 0.04, "tau_syn": 0.01},
}


@pytest.fixture(autouse=True)
def one_thread():
    torch.set_num_threads(1)


def test_default_train_config_matches_the_paper():
    cfg = TrainConfig()
    assert (cfg.episodes, cfg.gamma, cfg.buffer_size, cfg.batch_size, cfg.target_sync) == (800, 0.9, 100_000, 128, 500)
    assert (cfg.lr, cfg.grad_clip, cfg.learning_starts) == (0.005, 1.0, 1000)
    assert (cfg.tau0, cfg.tau_decay, cfg.tau_min, cfg.epsilon) == (1.0, 0.999, 0.05, 0.01)
    assert cfg.env_seed(3, 7) == 300_007


def test_training_seeds_never_touch_validation_or_test_seeds():
    TrainConfig().check_seeds(1)
    with pytest.raises(ConfigError, match="overlap the reserved seeds 1000..1099"):
        TrainConfig(episodes=1500).check_seeds(0)


def test_bad_train_config_is_named():
    with pytest.raises(ConfigError, match="train.episodes"):
        TrainConfig(episodes=-1)
    with pytest.raises(ConfigError, match="warmup"):
        TrainConfig.from_dict({"warmup": 3})


def test_unknown_agent_is_named(tmp_path):
    with pytest.raises(ConfigError, match="agent 'qsnm' is unknown; choose one of qtable, mlp, snn, qmlp, qsnn"):
        train("qsnm", {}, ENV20, SHORT, 1, tmp_path)


def test_boltzmann_exploration():
    rng = np.random.default_rng(0)
    q = np.array([0.0, 0.0, 5.0, 0.0, 0.0])
    draws = [boltzmann_action(q, 0.05, 0.0, [True] * 5, rng) for _ in range(200)]
    assert set(draws) == {2}  # a cold softmax is greedy
    draws = [boltzmann_action(q, 1e6, 0.0, [True] * 5, rng) for _ in range(2000)]
    assert np.bincount(draws, minlength=5).min() > 300  # a hot one is uniform
    draws = [boltzmann_action(q, 0.05, 1.0, [False, False, False, True, True], rng) for _ in range(200)]
    assert set(draws) == {3, 4}  # ε picks among valid actions only


def test_replay_buffer_wraps_and_round_trips():
    buffer = ReplayBuffer(3)
    for i in range(5):
        buffer.add(i, i % 5, float(i), i + 1, i == 4)
    assert buffer.size == 3 and buffer.states.tolist() == [3, 4, 2]
    copy = ReplayBuffer(3)
    copy.load_state_dict(buffer.state_dict())
    assert copy.states.tolist() == buffer.states.tolist() and copy.position == buffer.position


@pytest.mark.parametrize("agent", list(HPARAMS))
def test_every_agent_trains_converts_and_evaluates(agent, tmp_path):
    model = train(agent, HPARAMS[agent], ENV20, SHORT, 1, tmp_path)
    log = pd.read_parquet(tmp_path / "train_log.parquet")
    assert list(log.columns) == list(train_module.LOG_COLUMNS) and len(log) == 6
    assert log["env_seed"].tolist() == [100_000 + k for k in range(6)]
    assert log["outcome"].isin(["goal", "static", "dynamic", "out_of_bounds", "timeout"]).all()
    if agent != "qtable":
        assert log["mean_loss"].notna().any()  # the DQN update path ran
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["config"]["agent"] == agent and meta["seed"] == 1 and meta["versions"]["torch"]
    assert parquet_meta(tmp_path / "train_log.parquet")["config"]["hparams"] == HPARAMS[agent]
    assert not (tmp_path / "checkpoint.pt").exists()
    table = build_qtable(model, encoding_seed=0)
    assert table.shape == (2560, 5) and np.isfinite(table).all()
    save_qtable(tmp_path / "q.npz", table, {"encoding_seed": 0})
    loaded, loaded_meta = load_qtable(tmp_path / "q.npz")
    np.testing.assert_array_equal(loaded, table)
    assert loaded_meta == {"encoding_seed": 0}
    episodes = evaluate_policy(table, ENV20, [1000, 1001, 1002])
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

    real_episode = train_module._run_episode
    calls = {"n": 0}

    def dies_in_episode_seven(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 7:
            raise KeyboardInterrupt
        return real_episode(*args, **kwargs)

    monkeypatch.setattr(train_module, "_run_episode", dies_in_episode_seven)
    with pytest.raises(KeyboardInterrupt):
        train(agent, HPARAMS[agent], ENV20, config, 1, tmp_path / "run")
    assert (tmp_path / "run" / "checkpoint.pt").exists() and not (tmp_path / "run" / "model.pt").exists()
    monkeypatch.setattr(train_module, "_run_episode", real_episode)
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
    with pytest.raises(ArtefactError, match="another configuration; delete it"):
        train("qtable", {}, ENV20, config, 2, tmp_path)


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


def test_tabular_agent_and_mlp_learn(tmp_path):
    """On 20×20 both clearly beat a random policy on the validation seeds (a random policy gets 0)."""
    validation = range(1000, 1100)
    rng = np.random.default_rng(0)
    random_sr = summarize(evaluate_with(lambda s: int(rng.integers(5)), ENV20, validation))["sr"]
    assert random_sr <= 0.05
    tabular = train("qtable", {}, ENV20, TrainConfig(), 1, tmp_path / "qtable")
    tabular_sr = summarize(evaluate_policy(build_qtable(tabular, 0), ENV20, validation))["sr"]
    mlp = train("mlp", {"activation": "relu"}, ENV20, TrainConfig(episodes=400), 1, tmp_path / "mlp")
    mlp_sr = summarize(evaluate_policy(build_qtable(mlp, 0), ENV20, validation))["sr"]
    assert tabular_sr >= random_sr + 0.5
    assert mlp_sr >= random_sr + 0.3
