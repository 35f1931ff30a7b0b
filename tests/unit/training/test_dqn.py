"""The DQN learner (paper §III-C): replay of stored spike trains, learning starts, target syncs."""

import numpy as np
import torch

from qspirl.agents.replay import ReplayBuffer
from qspirl.training.config import TrainConfig
from qspirl.training.dqn import DQNLearner

SNN = {"f_max": 100, "num_steps": 5, "dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01}


def test_spiking_agent_replays_the_spike_train_it_acted_on(monkeypatch):
    """stored: one Poisson draw per visited state, used for the action and replayed by every update."""
    learner = DQNLearner("snn", SNN, TrainConfig(learning_starts=0, batch_size=4), 1)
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
    fresh = DQNLearner("snn", SNN, TrainConfig(spike_replay="fresh"), 1)
    assert fresh.observe(5).spikes is None and fresh.buffer.fields == ReplayBuffer.FIELDS


def test_no_update_before_learning_starts_then_one_loss_per_step():
    config = TrainConfig(learning_starts=3, batch_size=2, buffer_size=8, target_sync=100)
    learner = DQNLearner("mlp", {"activation": "relu"}, config, 1)
    losses = []
    for step in range(5):
        state, following = learner.observe(step), learner.observe(step + 1)
        learner.store(state, 2, -1.0, following, False)
        losses.append(learner.update())
    assert losses[:3] == [None, None, None] and all(isinstance(loss, float) for loss in losses[3:])


def test_the_target_network_follows_the_online_one_every_target_sync_steps():
    config = TrainConfig(learning_starts=0, batch_size=1, buffer_size=8, target_sync=3)
    learner = DQNLearner("mlp", {"activation": "relu"}, config, 1)

    def same() -> bool:
        online, target = learner.online.state_dict(), learner.target.state_dict()
        return all(torch.equal(online[name], target[name]) for name in online)

    assert same()
    for step in range(1, 4):
        learner.store(learner.observe(step), 1, 1.0, learner.observe(step + 1), False)
        learner.update()
        learner.sync()
        assert same() == (step == 3)


def test_the_same_seed_gives_the_same_learner_and_its_state_round_trips():
    config = TrainConfig(learning_starts=0, batch_size=2, buffer_size=8)
    first, second = (DQNLearner("snn", SNN, config, 4) for _ in range(2))
    for learner in (first, second):
        for step in range(3):
            learner.store(learner.observe(step), 0, 0.5, learner.observe(step + 1), step == 2)
            learner.update()
    np.testing.assert_array_equal(first.q_values(first.observe(7)), second.q_values(second.observe(7)))
    restored = DQNLearner("snn", SNN, config, 9)
    restored.load_state_dict(first.state_dict())
    assert restored.steps == first.steps == 3
    np.testing.assert_array_equal(restored.q_values(first.observe(11)), first.q_values(first.observe(11)))
