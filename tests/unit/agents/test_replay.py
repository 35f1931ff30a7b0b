"""The replay buffer: it wraps, round-trips its state and keeps spike trains bit for bit."""

import numpy as np

from qspirl.agents.replay import Observation, ReplayBuffer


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
    assert (
        batch["spikes"].shape == (10, 16, 29) and batch["spikes"].dtype == bool and batch["spikes"].flags.c_contiguous
    )
    for index, spikes, following in zip(batch["states"], batch["spikes"].swapaxes(0, 1),
                                        batch["next_spikes"].swapaxes(0, 1), strict=True):  # fmt: skip
        np.testing.assert_array_equal(spikes, trains[index])
        np.testing.assert_array_equal(following, trains[index + 1])
    copy = ReplayBuffer(8, spike_steps=10)
    copy.load_state_dict(buffer.state_dict())
    np.testing.assert_array_equal(copy.spikes, buffer.spikes)
