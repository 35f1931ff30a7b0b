"""Training, Q-table conversion and greedy evaluation, end to end on small budgets."""

import json
import math

import numpy as np
import pandas as pd
import pytest
import torch

from qspirl.agents.exploration import boltzmann_action
from qspirl.agents.networks import build_network
from qspirl.agents.replay import Observation, ReplayBuffer
from qspirl.artefacts import parquet_meta
from qspirl.env import state as state_codec
from qspirl.env.grid import EnvConfig
from qspirl.errors import ArtefactError, ConfigError
from qspirl.evaluation.evaluate import EPISODE_COLUMNS, evaluate_policy, evaluate_with
from qspirl.evaluation.metrics import summarize
from qspirl.training import trainer as train_module
from qspirl.training.config import TrainConfig, run_streams
from qspirl.training.qtable import build_qtable, greedy_policy, load_qtable, save_qtable, table_from_network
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


@pytest.fixture(autouse=True)
def one_thread():
    torch.set_num_threads(1)


def test_default_train_config_matches_the_paper():
    cfg = TrainConfig()
    assert (cfg.episodes, cfg.gamma, cfg.buffer_size, cfg.batch_size, cfg.target_sync) == (800, 0.9, 100_000, 128, 500)
    assert (cfg.lr, cfg.grad_clip, cfg.learning_starts) == (0.005, 1.0, 1000)
    assert (cfg.tau0, cfg.tau_decay, cfg.tau_min, cfg.epsilon) == (1.0, 0.999, 0.05, 0.01)
    assert (cfg.tau_schedule, cfg.explore_valid_only, cfg.tabular_lr) == ("per_step", True, 0.005)
    assert (cfg.episode_seeds, cfg.spike_replay) == ("shared", "stored")


def test_episode_seeds_shared_by_default_per_run_as_a_switch():
    assert [TrainConfig().env_seed(run, 7) for run in (1, 3)] == [7, 7]
    assert TrainConfig(episode_seeds="per_run").env_seed(3, 7) == 300_007
    with pytest.raises(ConfigError, match="train.episode_seeds='every' is unknown; choose one of shared, per_run"):
        TrainConfig(episode_seeds="every")


def test_temperature_decays_per_step_to_its_floor():
    cfg = TrainConfig()
    assert cfg.temperature(episode=0, step=1) == pytest.approx(0.999)
    assert cfg.temperature(episode=0, step=1000) == pytest.approx(0.999**1000)
    floor_step = math.ceil(math.log(0.05) / math.log(0.999))  # 2995: "about 3,000 steps"
    assert cfg.temperature(0, floor_step - 1) > 0.05 and cfg.temperature(0, floor_step) == 0.05
    per_episode = TrainConfig(tau_schedule="per_episode")
    assert per_episode.temperature(episode=10, step=5000) == pytest.approx(0.999**10)
    assert per_episode.temperature(episode=799, step=1) > 0.44  # never near its floor in 800 episodes


def test_training_seeds_never_touch_validation_or_test_seeds():
    TrainConfig().check_seeds(1)
    with pytest.raises(ConfigError, match="overlap the reserved seeds 1000..1099"):
        TrainConfig(episodes=1500).check_seeds(1)
    with pytest.raises(ConfigError, match="overlap the reserved seeds 1000..1099"):
        TrainConfig(episodes=1500, episode_seeds="per_run").check_seeds(0)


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


def test_boltzmann_samples_the_valid_actions_only():
    rng = np.random.default_rng(0)
    q = np.array([9.0, 0.0, 0.0, 0.0, 0.0])
    valid = [False, True, True, True, True]
    draws = [boltzmann_action(q, 1.0, 0.0, valid, rng) for _ in range(2000)]
    assert 0 not in draws and np.bincount(draws, minlength=5)[1:].min() > 400  # uniform over the four
    draws = [boltzmann_action(q, 1.0, 0.0, valid, rng, valid_only=False) for _ in range(200)]
    assert np.mean(np.array(draws) == 0) > 0.9  # over all five the invalid best one dominates


def test_boltzmann_probabilities_by_hand():
    """softmax((1, 2)/0.5) over the two valid actions: P(second) = 1 / (1 + e^-2) = 0.8808."""
    rng = np.random.default_rng(1)
    q = np.array([5.0, 1.0, 2.0, 7.0, 7.0])
    draws = [boltzmann_action(q, 0.5, 0.0, [False, True, True, False, False], rng) for _ in range(20_000)]
    assert set(draws) == {1, 2}
    assert np.mean(np.array(draws) == 2) == pytest.approx(1 / (1 + math.exp(-2)), abs=0.01)


def test_run_streams_are_independent_and_seeded():
    a, b = run_streams(1), run_streams(1)
    assert [s.generate_state(2).tolist() for s in a.values()] == [s.generate_state(2).tolist() for s in b.values()]
    states = [tuple(s.generate_state(2)) for s in run_streams(1).values()] + [
        tuple(run_streams(2)["explore"].generate_state(2))
    ]
    assert len(set(states)) == len(states)


def test_replay_buffer_wraps_and_round_trips():
    buffer = ReplayBuffer(3)
    for i in range(5):
        buffer.add(Observation(i), i % 5, float(i), Observation(i + 1), i == 4)
    assert buffer.size == 3 and buffer.states.tolist() == [3, 4, 2]
    copy = ReplayBuffer(3)
    copy.load_state_dict(buffer.state_dict())
    assert copy.states.tolist() == buffer.states.tolist() and copy.position == buffer.position


def test_replay_buffer_stores_spike_trains_bit_exact():
    rng = np.random.default_rng(0)
    trains = rng.random((4, 10, 29)) < 0.3
    buffer = ReplayBuffer(8, spike_steps=10)
    for i in range(3):
        buffer.add(Observation(i, trains[i]), 0, 0.0, Observation(i + 1, trains[i + 1]), False)
    batch = buffer.sample(16, np.random.default_rng(1))
    for index, spikes, following in zip(batch["states"], batch["spikes"], batch["next_spikes"], strict=True):
        np.testing.assert_array_equal(spikes, trains[index])
        np.testing.assert_array_equal(following, trains[index + 1])
    copy = ReplayBuffer(8, spike_steps=10)
    copy.load_state_dict(buffer.state_dict())
    np.testing.assert_array_equal(copy.spikes, buffer.spikes)


def test_spiking_agent_replays_the_spike_train_it_acted_on(monkeypatch):
    """stored: one Poisson draw per visited state, used for the action and replayed by every update."""
    learner = train_module.make_learner("snn", HPARAMS["snn"], TrainConfig(learning_starts=0, batch_size=4), 1)
    drawn = []
    real_encode = learner.online.encode

    def recording_encode(x, generator):
        spikes = real_encode(x, generator)
        drawn.append(spikes[:, 0].numpy().astype(bool))
        return spikes

    monkeypatch.setattr(learner.online, "encode", recording_encode)
    first, second = learner.observe(5), learner.observe(9)
    np.testing.assert_array_equal(first.spikes, drawn[0])
    np.testing.assert_array_equal(second.spikes, drawn[1])
    learner.store(first, 2, 1.0, second, False)
    learner.update()
    assert len(drawn) == 2  # learning drew no new spikes
    batch = learner.buffer.sample(4, np.random.default_rng(0))
    for spikes, following in zip(batch["spikes"], batch["next_spikes"], strict=True):
        np.testing.assert_array_equal(spikes, drawn[0])
        np.testing.assert_array_equal(following, drawn[1])
    fresh = train_module.make_learner("snn", HPARAMS["snn"], TrainConfig(spike_replay="fresh"), 1)
    assert fresh.observe(5).spikes is None and fresh.buffer.fields == ReplayBuffer.FIELDS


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
    assert parquet_meta(tmp_path / "train_log.parquet")["config"]["hparams"] == HPARAMS[agent]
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


def test_encoding_draws_average_successive_realisations_of_one_seeded_generator():
    """One draw is the one-realisation table bit for bit (the network on every one-hot state, one
    generator seeded by the encoding seed); ten are the mean of the ten single-draw tables that one
    generator draws in turn (the authors' ``load_from_model(num_samples=10)``); a dense network is
    queried once whatever the count. (The layers start firing, so that the draws differ.)"""
    torch.manual_seed(0)
    network = build_network("snn", {**HPARAMS["snn"], "dt": 0.01, "f_max": 20, "init": "firing"}).eval()
    states = torch.from_numpy(np.array(state_codec.one_hot_table()))
    with torch.no_grad():
        generator = torch.Generator().manual_seed(7)
        singles = [network(states, generator=generator).double().numpy() for _ in range(10)]
    np.testing.assert_array_equal(table_from_network(network, 7), singles[0])
    np.testing.assert_array_equal(table_from_network(network, 7, encoding_draws=1), singles[0])
    averaged = table_from_network(network, 7, encoding_draws=10)
    np.testing.assert_allclose(averaged, np.mean(singles, axis=0), rtol=0, atol=1e-12)
    assert not np.array_equal(averaged, singles[0])
    dense = build_network("mlp", HPARAMS["mlp"]).eval()
    np.testing.assert_array_equal(table_from_network(dense, 7, encoding_draws=10), table_from_network(dense, 7))
    with pytest.raises(ValueError, match="encoding_draws is 0; a Q-table needs at least one encoding draw"):
        table_from_network(network, 7, encoding_draws=0)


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
