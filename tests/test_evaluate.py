"""Greedy evaluation: the valid-action mask, path lengths in metres, the unmasked protocol."""

import math

import numpy as np
import pytest

from qspirl.env import EnvConfig, GridNavEnv
from qspirl.evaluate import evaluate_policy, masked_argmax, run_episode, table_policy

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
    unmasked = evaluate_policy(table, ENV20, [2000, 2001], mask_invalid=False)
    masked = evaluate_policy(table, ENV20, [2000, 2001])
    assert (unmasked["outcome"] == "out_of_bounds").all() and (unmasked["steps"] == 2).all()
    assert not (masked["outcome"] == "out_of_bounds").any()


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
