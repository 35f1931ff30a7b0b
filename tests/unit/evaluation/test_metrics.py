"""Hand-checked metric values, shortest paths on drawn grids, and a scipy reference check."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import lil_matrix
from scipy.sparse.csgraph import dijkstra

from qspirl.errors import ConfigError, UnreachableGoalError
from qspirl.evaluation.metrics import (
    SQRT2,
    SUMMARY_KEYS,
    episode_spl,
    mean_se,
    octile_distance,
    other_protocol,
    path_length,
    shortest_path_length,
    shortest_path_or_nan,
    step_cost,
    summarize,
    turn_rate,
)


def test_step_cost_axis_and_diagonal():
    assert step_cost((3, 3), (4, 3)) == 1.0
    assert step_cost((3, 3), (3, 2)) == 1.0
    assert step_cost((3, 3), (2, 4)) == SQRT2


@pytest.mark.parametrize("b", [(3, 3), (5, 3), (4, 5)])
def test_step_cost_rejects_non_moves(b):
    with pytest.raises(ValueError, match="not one 8-connected move"):
        step_cost((3, 3), b)


def test_path_length_sums_steps():
    # (0,0)->(1,0) axis, ->(2,1) diagonal, ->(2,2) axis, ->(3,3) diagonal: 2 + 2*sqrt(2).
    assert path_length([(0, 0), (1, 0), (2, 1), (2, 2), (3, 3)]) == pytest.approx(2 + 2 * SQRT2)
    assert path_length(np.array([[1, 1], [2, 2], [3, 3]])) == 2 * SQRT2
    assert path_length([(5, 5)]) == 0.0


def test_turn_rate():
    # Actions 2 = forward: 2 of 5 are turns.
    assert turn_rate([2, 0, 2, 4, 2]) == pytest.approx(0.4)
    assert turn_rate([2, 2, 2]) == 0.0
    assert turn_rate([1, 3], forward_action=1) == 0.5
    assert math.isnan(turn_rate([]))


def test_episode_spl():
    assert episode_spl(True, 10.0, 8.0) == pytest.approx(0.8)
    assert episode_spl(True, 7.0, 8.0) == 1.0  # L < L* cannot beat 1
    assert episode_spl(False, 10.0, 8.0) == 0.0
    assert episode_spl(False, 3.0, math.nan) == 0.0
    assert episode_spl(True, 0.0, 0.0) == 1.0


def test_mean_se_small_cases():
    assert mean_se([1.0, 3.0]) == pytest.approx((2.0, 1.0))  # std ddof1 = sqrt(2), / sqrt(2)
    mean, se = mean_se([4.0])
    assert mean == 4.0 and math.isnan(se)
    assert all(math.isnan(v) for v in mean_se([]))


def test_success_rate_matches_paper_table():
    # 96 of 100: var(ddof 1) = 100/99 * 0.96 * 0.04 = 0.0387879, sd 0.196946, SE 0.0196946.
    frame = pd.DataFrame(
        {
            "success": [True] * 96 + [False] * 4,
            "path_length": 40.0,
            "shortest_path_length": 38.0,
            "turn_rate": 0.1,
        }
    )
    summary = summarize(frame)
    assert round(summary["sr"], 4) == 0.96
    assert round(summary["sr_se"], 4) == 0.0197
    assert summary["n_episodes"] == 100 and summary["n_success"] == 96


def test_summarize_hand_checked_frame():
    # Episodes (success, L, L*, TR): (T, 10, 8, .2) (T, 12, 6, .4) (T, 5, 5, 0) (F, 3, nan, 1).
    # SR: [1,1,1,0] mean .75; squared deviations 3*.0625 + .5625 = .75, /3 = .25, sd .5, SE .25.
    # SPL: [.8, .5, 1, 0] mean 2.3/4 = .575; deviations .225 -.075 .425 -.575, squares sum
    #      .050625 + .005625 + .180625 + .330625 = .5675; SE = sqrt(.5675/3)/2 = 0.217466.
    # PL (successes): [10, 12, 5] mean 9; squares 1 + 9 + 16 = 26, var 13; SE = sqrt(13/3) = 2.08167.
    # TR (successes): [.2, .4, 0] mean .2; squares 0 + .04 + .04 = .08, var .04; SE = .2/sqrt(3).
    frame = pd.DataFrame(
        {
            "success": [True, True, True, False],
            "path_length": [10.0, 12.0, 5.0, 3.0],
            "shortest_path_length": [8.0, 6.0, 5.0, math.nan],
            "turn_rate": [0.2, 0.4, 0.0, 1.0],
        }
    )
    summary = summarize(frame)
    expected = {
        "sr": 0.75,
        "sr_se": 0.25,
        "spl": 0.575,
        "spl_se": math.sqrt(0.5675 / 3) / 2,
        "pl": 9.0,
        "pl_se": math.sqrt(13 / 3),
        "tr": 0.2,
        "tr_se": 0.2 / math.sqrt(3),
    }
    for key, value in expected.items():
        assert summary[key] == pytest.approx(value), key
    assert summary["n_episodes"] == 4 and summary["n_success"] == 3
    assert tuple(summary) == SUMMARY_KEYS  # the tables that hold a summary take their columns from it


def test_summarize_without_successes_gives_nan_pl_tr():
    frame = pd.DataFrame(
        {
            "success": [False, False],
            "path_length": [3.0, 4.0],
            "shortest_path_length": [5.0, math.nan],
            "turn_rate": [0.5, 0.5],
        }
    )
    summary = summarize(frame)
    assert summary["sr"] == 0.0 and summary["spl"] == 0.0
    assert math.isnan(summary["pl"]) and math.isnan(summary["tr"])


def test_summarize_names_missing_columns():
    with pytest.raises(ValueError, match="shortest_path_length.*turn_rate"):
        summarize(pd.DataFrame({"success": [True], "path_length": [1.0]}))


def test_shortest_path_on_empty_grid_is_octile():
    # (1,1)->(19,19): 18 diagonals; (0,0)->(4,2): 2 axis + 2 diagonal.
    assert shortest_path_length(20, [], (1, 1), (19, 19)) == 18 * SQRT2
    assert shortest_path_length(5, [], (0, 0), (4, 2)) == 2 + 2 * SQRT2
    assert shortest_path_length(5, [], (2, 3), (2, 3)) == 0.0
    assert shortest_path_length(5, [(-1, 0), (5, 5)], (0, 0), (4, 4)) == 4 * SQRT2  # off-grid


def test_shortest_path_detours_around_wall():
    # 5x5 grid, wall at x = 2 for y = 0..3 (gap at y = 4):
    #   y=4  . . o . .
    #   y=3  . . # . .
    #   y=2  . . # . .
    #   y=1  . . # . .
    #   y=0  S . # . G
    # S(0,0)->(2,4): dx 2, dy 4 -> 2 axis + 2 diagonal, e.g. (0,1)(0,2)(1,3)(2,4); mirror to G.
    wall = [(2, y) for y in range(4)]
    assert shortest_path_length(5, wall, (0, 0), (4, 0)) == pytest.approx(4 + 4 * SQRT2)


def test_diagonal_corner_cutting_is_allowed():
    # S at (0,0), G at (1,1), both side cells blocked: the environment lets the agent slip through.
    assert shortest_path_length(2, [(1, 0), (0, 1)], (0, 0), (1, 1)) == SQRT2


def test_unreachable_goal():
    # Goal (2,2) boxed in by (1,1), (1,2), (2,1) on a 3x3 grid.
    box = [(1, 1), (1, 2), (2, 1)]
    with pytest.raises(UnreachableGoalError, match=r"\(2, 2\).*\(0, 0\).*3x3"):
        shortest_path_length(3, box, (0, 0), (2, 2))
    assert math.isnan(shortest_path_or_nan(3, box, (0, 0), (2, 2)))
    with pytest.raises(UnreachableGoalError, match="goal cell is a static obstacle"):
        shortest_path_length(3, [(2, 2)], (0, 0), (2, 2))


def test_start_outside_grid_is_a_config_error():
    with pytest.raises(ConfigError, match="outside the 3x3 grid"):
        shortest_path_length(3, [], (0, 3), (2, 2))


def _random_grid(rng: np.random.Generator, size: int, density: float):
    """Obstacle cells plus a free start and goal."""
    free = rng.random((size, size)) >= density
    cells = np.argwhere(free)
    start, goal = (tuple(int(v) for v in cells[i]) for i in rng.choice(len(cells), 2))
    obstacles = [tuple(int(v) for v in c) for c in np.argwhere(~free)]
    return obstacles, start, goal


def _scipy_shortest(size: int, obstacles, start, goal) -> float:
    """Reference: scipy Dijkstra on the explicit 8-connected graph of free cells."""
    blocked = {tuple(c) for c in obstacles}
    graph = lil_matrix((size * size, size * size))
    for x in range(size):
        for y in range(size):
            if (x, y) in blocked:
                continue
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    nx, ny = x + dx, y + dy
                    inside = 0 <= nx < size and 0 <= ny < size
                    if (dx or dy) and inside and (nx, ny) not in blocked:
                        graph[x * size + y, nx * size + ny] = SQRT2 if dx and dy else 1.0
    distances = dijkstra(graph.tocsr(), indices=start[0] * size + start[1])
    return float(distances[goal[0] * size + goal[1]])


@pytest.mark.parametrize("seed", range(8))
def test_shortest_path_matches_scipy_dijkstra(seed):
    # Dense grids (seeds 4..7) wall some goals off: scipy gives inf where we give NaN.
    rng = np.random.default_rng(seed)
    size = int(rng.integers(6, 16))
    obstacles, start, goal = _random_grid(rng, size, density=0.35 if seed < 4 else 0.6)
    expected = _scipy_shortest(size, obstacles, start, goal)
    ours = shortest_path_or_nan(size, obstacles, start, goal)
    if math.isinf(expected):
        assert math.isnan(ours)
    else:
        assert ours == pytest.approx(expected, rel=1e-12)


@st.composite
def grids(draw):
    """A size, a random obstacle set, and free start and goal cells."""
    size = draw(st.integers(2, 12))
    cell = st.tuples(st.integers(0, size - 1), st.integers(0, size - 1))
    start, goal = draw(cell), draw(cell)
    obstacles = draw(st.sets(cell, max_size=size * size // 2))
    return size, sorted(obstacles - {start, goal}), start, goal


@settings(max_examples=150, deadline=None)
@given(grids())
def test_shortest_path_properties(grid):
    size, obstacles, start, goal = grid
    octile = octile_distance(start, goal)
    assert shortest_path_length(size, [], start, goal) == octile
    forward = shortest_path_or_nan(size, obstacles, start, goal)
    backward = shortest_path_or_nan(size, obstacles, goal, start)
    if math.isnan(forward):
        assert math.isnan(backward)
    else:
        assert forward >= octile
        assert forward == backward  # same move counts, so the same float


def test_the_other_protocol_of_each_and_an_unknown_one():
    assert (other_protocol("unmasked"), other_protocol("masked")) == ("masked", "unmasked")
    with pytest.raises(ValueError, match="protocol 'greedy' is unknown; choose one of unmasked, masked"):
        other_protocol("greedy")
