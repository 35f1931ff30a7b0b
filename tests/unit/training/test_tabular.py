"""The tabular Q-learner (paper §III-B): one TD(0) step per environment step, by hand."""

import numpy as np
import pytest

from qspirl.training.config import TrainConfig
from qspirl.training.tabular import TabularLearner


def test_a_zero_table_of_the_full_state_space():
    learner = TabularLearner(TrainConfig())
    assert learner.table.shape == (2560, 5) and not learner.table.any()
    assert learner.q_values(learner.observe(7)).tolist() == [0.0] * 5 and learner.observe(7).spikes is None


@pytest.mark.parametrize("done", [False, True])
def test_one_td_step_by_hand(done):
    config = TrainConfig(gamma=0.9, tabular_lr=0.5)
    learner = TabularLearner(config)
    learner.table[4] = [1.0, 2.0, 3.0, 0.0, 0.0]
    learner.store(learner.observe(3), 1, -1.0, learner.observe(4), done)
    learner.update()
    target = -1.0 if done else -1.0 + 0.9 * 3.0
    assert learner.table[3, 1] == pytest.approx(0.5 * target)
    assert np.count_nonzero(learner.table[3]) == 1


def test_each_transition_is_learnt_once_and_there_is_no_target():
    learner = TabularLearner(TrainConfig(tabular_lr=1.0))
    learner.store(learner.observe(0), 2, 10.0, learner.observe(1), True)
    learner.update()
    learner.update()  # nothing stored since: no second step
    learner.sync()
    assert learner.table[0, 2] == 10.0


def test_the_table_round_trips_through_its_state_and_payload():
    learner = TabularLearner(TrainConfig())
    learner.table[5, 3] = 2.5
    restored = TabularLearner(TrainConfig())
    restored.load_state_dict(learner.state_dict())
    np.testing.assert_array_equal(restored.table, learner.table)
    np.testing.assert_array_equal(learner.model_payload()["table"].numpy(), learner.table)
