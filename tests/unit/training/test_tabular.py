"""The tabular Q-learner (paper §III-B) of a bundle: one TD(0) step per run and environment step, by hand."""

import numpy as np
import pytest

from qspirl.training.config import TrainConfig
from qspirl.training.tabular import TabularLearner


def test_zero_tables_of_the_full_state_space():
    learner = TabularLearner(TrainConfig(), runs=2)
    assert learner.tables.shape == (2, 2560, 5) and not learner.tables.any()
    observations = learner.observe([0, 1], [7, 8])
    assert learner.q_values(observations).tolist() == [[0.0] * 5] * 2 and observations[0].spikes is None


@pytest.mark.parametrize("done", [False, True])
def test_one_td_step_by_hand(done):
    config = TrainConfig(gamma=0.9, tabular_lr=0.5)
    learner = TabularLearner(config, runs=2)
    learner.tables[1, 4] = [1.0, 2.0, 3.0, 0.0, 0.0]
    (a, b), (a_next, b_next) = learner.observe([0, 1], [3, 3]), learner.observe([0, 1], [4, 4])
    learner.store([(a, 1, -1.0, a_next, done), (b, 1, -1.0, b_next, done)])
    learner.update()
    target = -1.0 if done else -1.0 + 0.9 * 3.0
    assert learner.tables[1, 3, 1] == pytest.approx(0.5 * target)
    assert learner.tables[0, 3, 1] == pytest.approx(-0.5)
    assert np.count_nonzero(learner.tables[:, 3]) == 2


def test_each_transition_is_learnt_once_and_there_is_no_target():
    learner = TabularLearner(TrainConfig(tabular_lr=1.0))
    (state,), (following,) = learner.observe([0], [0]), learner.observe([0], [1])
    learner.store([(state, 2, 10.0, following, True)])
    learner.update()
    learner.update()  # nothing stored since: no second step
    learner.sync()
    assert learner.tables[0, 0, 2] == 10.0


def test_the_tables_round_trip_through_state_payload_and_leaving():
    learner = TabularLearner(TrainConfig(), runs=3)
    learner.tables[2, 5, 3] = 2.5
    restored = TabularLearner(TrainConfig(), runs=3)
    restored.load_state_dict(learner.state_dict())
    np.testing.assert_array_equal(restored.tables, learner.tables)
    learner.keep([2])
    np.testing.assert_array_equal(learner.model_payload(0)["table"].numpy(), restored.tables[2])
