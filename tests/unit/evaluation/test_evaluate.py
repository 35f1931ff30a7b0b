"""Greedy evaluation: both protocols (unmasked, the paper's; masked), path lengths in metres."""

import math

import numpy as np
import pytest

from qspirl.constants import protocol_of
from qspirl.env.grid import EnvConfig, GridNavEnv
from qspirl.errors import ArtefactError
from qspirl.evaluation.evaluate import EPISODE_COLUMNS, evaluate_policy, masked_argmax, run_episode, table_policy
from qspirl.evaluation.metrics import of_protocol, summarize

ENV20 = EnvConfig.for_size(20)


def test_masked_argmax_by_hand():
    assert masked_argmax([0.0, 5.0, 1.0, 1.0, 0.0], [True, False, True, True, True]) == 2  # first of the tied best
    assert masked_argmax([0.0, 5.0, 1.0, 1.0, 0.0], [True] * 5) == 1
    assert masked_argmax([3.0, 1.0, 2.0, 0.0, 0.0], [False] * 5) == 0  # nothing valid: over all


def test_masked_policy_never_leaves_the_grid_where_the_table_would():
    """A table whose best action everywhere is −45°: unmasked, the agent at (1, 1) facing east steps to
    (2, 0) heading south-east, then south off the grid; masked, it never picks a move off the grid."""
    table = np.zeros((2560, 5))
    table[:, 1] = 1.0
    episodes = evaluate_policy(table, ENV20, [2000, 2001])
    unmasked, masked = of_protocol(episodes, "unmasked"), of_protocol(episodes, "masked")
    assert (unmasked["outcome"] == "out_of_bounds").all() and (unmasked["steps"] == 2).all()
    assert not (masked["outcome"] == "out_of_bounds").any()
    assert list(unmasked["seed"]) == list(masked["seed"]) == [2000, 2001]


def test_every_evaluation_plays_both_protocols_the_papers_first():
    """One row per protocol and seed, unmasked (the paper's argmax over all five) first; the unmasked
    rows are exactly the default table policy's episodes, the masked ones the masked policy's."""
    table = np.random.default_rng(0).normal(size=(2560, 5))
    episodes = evaluate_policy(table, ENV20, [2000, 2001, 2002])
    assert list(episodes.columns) == list(EPISODE_COLUMNS)
    assert episodes["protocol"].tolist() == ["unmasked"] * 3 + ["masked"] * 3
    env = GridNavEnv(ENV20, training=False)
    for mask_invalid in (False, True):
        rows = of_protocol(episodes, protocol_of(mask_invalid))
        expected = [run_episode(table_policy(table, mask_invalid), env, seed) for seed in (2000, 2001, 2002)]
        assert rows["actions"].tolist() == [episode["actions"] for episode in expected]
    only = evaluate_policy(table, ENV20, [2000], protocols=("masked",))
    assert only["protocol"].tolist() == ["masked"]
    with pytest.raises(ValueError, match="protocol 'greedy' is unknown; choose one of unmasked, masked"):
        evaluate_policy(table, ENV20, [2000], protocols=("greedy",))
    with pytest.raises(ValueError, match="several greedy protocols; summarise one"):
        summarize(episodes)
    assert summarize(of_protocol(episodes, "masked"))["n_episodes"] == 3
    with pytest.raises(ArtefactError, match="no masked rows"):
        of_protocol(episodes.iloc[:3], "masked")
    with pytest.raises(ArtefactError, match="no protocol column"):
        of_protocol(episodes.drop(columns="protocol"), "masked")


def test_the_default_table_policy_is_the_papers_argmax_over_all_five():
    """π(s) = argmax_a Q(s, a) (paper §III-D): an invalid action is taken where it scores highest."""
    table = np.zeros((2560, 5))
    table[:, 0] = 1.0
    assert table_policy(table)(7, [False, True, True, True, True]) == 0
    assert table_policy(table, mask_invalid=True)(7, [False, True, True, True, True]) == 1


def test_policies_see_the_valid_mask():
    env = GridNavEnv(ENV20)
    seen = []

    def policy(state, valid):
        seen.append(list(valid))
        return 2

    run_episode(policy, env, 2000)
    assert seen[0] == [True] * 5 and all(len(mask) == 5 for mask in seen)


def test_path_lengths_are_in_metres():
    """Straight east from (1, 1) to (19, 1) on an empty 20×20 grid, then a goal far off: 18 cells."""
    env = GridNavEnv(ENV20.with_(n_static=0, n_dynamic=0, goal=(19, 1)))
    episode = run_episode(table_policy(np.tile([0.0, 0.0, 1.0, 0.0, 0.0], (2560, 1))), env, 2000)
    cell = 24.6 / (28 * math.sqrt(2))
    assert episode["outcome"] == "goal" and episode["steps"] == 18
    assert episode["path_length"] == pytest.approx(18 * cell)
    assert episode["shortest_path_length"] == pytest.approx(18 * cell)
    assert episode["spl"] == 1.0
    env = GridNavEnv(ENV20.with_(n_static=0, n_dynamic=0, goal=(19, 1), cell_size_m=1.0))
    assert run_episode(table_policy(np.tile([0.0, 0.0, 1.0, 0.0, 0.0], (2560, 1))), env, 2000)["path_length"] == 18
