"""Per-episode navigation metrics (path length, shortest path, turn rate, SPL) and their summary.

Move costs follow the paper: 1 per axis-aligned move, sqrt(2) per diagonal move. Lengths are
computed as ``n_axis + sqrt(2) * n_diagonal`` from integer move counts, so an executed path and the
shortest path with the same moves give bit-identical floats (SPL is exactly 1 for an optimal path).

The shortest path is 8-connected on the static obstacles and allows corner cutting: a diagonal
move between two free cells is allowed even when both cells beside it are obstacles, matching an
environment that checks only the cell a move lands on.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from ..constants import PROTOCOLS
from ..errors import ArtefactError, ConfigError, UnreachableGoalError

SQRT2: float = math.sqrt(2.0)
#: The eight king moves (dx, dy): four axis-aligned, then four diagonal.
NEIGHBOUR_OFFSETS: tuple[tuple[int, int], ...] = (
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
)
#: Columns :func:`summarize` needs.
SUMMARY_COLUMNS: tuple[str, ...] = ("success", "path_length", "shortest_path_length", "turn_rate")
#: The keys of :func:`summarize`, in order: each metric's mean and SE, then the episode counts.
SUMMARY_KEYS: tuple[str, ...] = (
    "sr",
    "sr_se",
    "spl",
    "spl_se",
    "pl",
    "pl_se",
    "tr",
    "tr_se",
    "n_episodes",
    "n_success",
)

Cell = tuple[int, int]


def _cost(n_axis: int, n_diagonal: int) -> float:
    """Length of a path with these move counts; one formula, so equal counts give equal floats."""
    return n_axis + SQRT2 * n_diagonal


def _move_kind(a: Sequence[int], b: Sequence[int]) -> int:
    """0 for an axis-aligned move, 1 for a diagonal one; ValueError for anything else."""
    (ax, ay), (bx, by) = (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))
    dx, dy = abs(bx - ax), abs(by - ay)
    if max(dx, dy) != 1:
        raise ValueError(
            f"cells {(ax, ay)} -> {(bx, by)} are not one 8-connected move apart; "
            "a trajectory must list every visited cell in order"
        )
    return dx + dy - 1


def step_cost(a: Sequence[int], b: Sequence[int]) -> float:
    """Cost of one move between neighbouring cells (x, y): 1 axis-aligned, sqrt(2) diagonal."""
    return SQRT2 if _move_kind(a, b) else 1.0


def path_length(positions: Sequence[Sequence[int]]) -> float:
    """Executed path length L: the sum of step costs over a trajectory that starts at its start."""
    kinds = [_move_kind(a, b) for a, b in zip(positions[:-1], positions[1:], strict=True)]
    n_diagonal = sum(kinds)
    return _cost(len(kinds) - n_diagonal, n_diagonal)


def octile_distance(a: Sequence[int], b: Sequence[int]) -> float:
    """Obstacle-free 8-connected distance: the admissible, consistent A* heuristic."""
    dx, dy = abs(int(b[0]) - int(a[0])), abs(int(b[1]) - int(a[1]))
    return _cost(max(dx, dy) - min(dx, dy), min(dx, dy))


def _check_cell(name: str, cell: Sequence[int], size: int) -> Cell:
    """The cell as a tuple of ints, or ConfigError when it lies outside the size x size grid."""
    x, y = int(cell[0]), int(cell[1])
    if not (0 <= x < size and 0 <= y < size):
        raise ConfigError(f"{name} {(x, y)} lies outside the {size}x{size} grid (0..{size - 1})")
    return x, y


def _unreachable(start: Cell, goal: Cell, size: int, why: str) -> UnreachableGoalError:
    """The error for a goal no path reaches, naming start, goal and grid size."""
    return UnreachableGoalError(
        f"goal {goal} cannot be reached from start {start} on the {size}x{size} grid: {why}; "
        "regenerate the obstacles or use shortest_path_or_nan to record NaN"
    )


def shortest_path_length(
    size: int, static_obstacles: Iterable[Sequence[int]], start: Sequence[int], goal: Sequence[int]
) -> float:
    """Shortest feasible length L* (A*, octile heuristic) around the static obstacles.

    Cells are (x, y) with 0 <= x, y < size; obstacle cells outside the grid block nothing.
    """
    if size < 1:
        raise ConfigError(f"grid size must be a positive integer, got {size}")
    start_cell, goal_cell = _check_cell("start", start, size), _check_cell("goal", goal, size)
    width = size + 2  # a frame of blocked cells around the grid saves the bounds checks
    blocked = bytearray([1]) * (width * width)
    for x in range(size):
        blocked[(x + 1) * width + 1 : (x + 1) * width + 1 + size] = bytes(size)
    for cell in static_obstacles:
        x, y = int(cell[0]), int(cell[1])
        if 0 <= x < size and 0 <= y < size:
            blocked[(x + 1) * width + y + 1] = 1
    for name, (x, y) in (("start", start_cell), ("goal", goal_cell)):
        if blocked[(x + 1) * width + y + 1]:
            raise _unreachable(start_cell, goal_cell, size, f"the {name} cell is a static obstacle")
    counts = _astar(width, blocked, start_cell, goal_cell)
    if counts is None:
        raise _unreachable(start_cell, goal_cell, size, "the static obstacles wall it off")
    return _cost(*counts)


def _astar(width: int, blocked: bytearray, start: Cell, goal: Cell) -> tuple[int, int] | None:
    """(n_axis, n_diagonal) of a shortest path on the framed flat grid; None if walled off."""
    steps = [(dx * width + dy, dx, dy, int(dx != 0 and dy != 0)) for dx, dy in NEIGHBOUR_OFFSETS]
    source = (start[0] + 1) * width + start[1] + 1
    target = (goal[0] + 1) * width + goal[1] + 1
    gx, gy = goal[0] + 1, goal[1] + 1
    best: dict[int, float] = {source: 0.0}
    closed: set[int] = set()
    heap = [(octile_distance(start, goal), 0, 0, source, start[0] + 1, start[1] + 1)]
    while heap:
        _, n_axis, n_diagonal, node, x, y = heapq.heappop(heap)
        if node == target:
            return n_axis, n_diagonal
        if node in closed:
            continue
        closed.add(node)
        for offset, dx, dy, diagonal in steps:
            nxt = node + offset
            if blocked[nxt] or nxt in closed:
                continue
            axis_next, diagonal_next = n_axis + 1 - diagonal, n_diagonal + diagonal
            g_next = _cost(axis_next, diagonal_next)
            if g_next < best.get(nxt, math.inf):
                best[nxt] = g_next
                hx, hy = abs(gx - x - dx), abs(gy - y - dy)
                h = abs(hx - hy) + SQRT2 * min(hx, hy)
                heapq.heappush(heap, (g_next + h, axis_next, diagonal_next, nxt, x + dx, y + dy))
    return None


def shortest_path_or_nan(
    size: int, static_obstacles: Iterable[Sequence[int]], start: Sequence[int], goal: Sequence[int]
) -> float:
    """As :func:`shortest_path_length`, but NaN for an unreachable goal so evaluation records it."""
    try:
        return shortest_path_length(size, static_obstacles, start, goal)
    except UnreachableGoalError:
        return math.nan


def turn_rate(actions: Sequence[int], forward_action: int = 2) -> float:
    """Share of actions that are not the forward (zero-yaw) action; NaN for an empty episode."""
    actions = np.asarray(actions)
    if actions.size == 0:
        return math.nan
    return float(np.mean(actions != forward_action))


def episode_spl(success: bool, path_length: float, shortest: float) -> float:
    """S * L* / max(L, L*): 0 for a failure (whatever L* is), 1 when L = L* = 0."""
    if not success:
        return 0.0
    longest = max(path_length, shortest)
    return 1.0 if longest == 0 else float(shortest / longest)


def mean_se(values: Iterable[float]) -> tuple[float, float]:
    """(mean, standard error) with SE = sample std (ddof 1) / sqrt(n); NaN where undefined."""
    array = np.asarray(list(values), dtype=float)
    if array.size == 0:
        return math.nan, math.nan
    if array.size == 1:
        return float(array[0]), math.nan
    return float(array.mean()), float(array.std(ddof=1) / math.sqrt(array.size))


def summarize(episodes: pd.DataFrame) -> dict[str, float | int]:
    """SR and SPL over all episodes, PL and TR over successful ones, each with its SE (of one protocol)."""
    missing = [column for column in SUMMARY_COLUMNS if column not in episodes.columns]
    if missing:
        raise ValueError(
            f"episode frame lacks column(s) {missing}; it needs {list(SUMMARY_COLUMNS)} "
            "(one row per episode, as qspirl.evaluation.evaluate.evaluate_policy writes)"
        )
    if "protocol" in episodes.columns and episodes["protocol"].nunique() > 1:
        raise ValueError("the episodes hold several greedy protocols; summarise one: of_protocol(episodes, name)")
    success = episodes["success"].to_numpy(dtype=bool)
    spl = [
        episode_spl(s, length, shortest)
        for s, length, shortest in zip(success, episodes["path_length"], episodes["shortest_path_length"], strict=True)
    ]
    summary: dict[str, float | int] = {}
    for key, values in (
        ("sr", success.astype(float)),
        ("spl", spl),
        ("pl", episodes["path_length"].to_numpy(dtype=float)[success]),
        ("tr", episodes["turn_rate"].to_numpy(dtype=float)[success]),
    ):
        summary[key], summary[f"{key}_se"] = mean_se(values)
    summary["n_episodes"] = int(success.size)
    summary["n_success"] = int(success.sum())
    return summary


def check_protocol(protocol: str) -> None:
    """Refuse a protocol name that is not one of :data:`PROTOCOLS`."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol {protocol!r} is unknown; choose one of {', '.join(PROTOCOLS)}")


def other_protocol(protocol: str) -> str:
    """The greedy protocol that is not ``protocol`` (the tables set the two side by side)."""
    check_protocol(protocol)
    return next(name for name in PROTOCOLS if name != protocol)


def of_protocol(
    table: pd.DataFrame, protocol: str, what: str = "episodes table", rerun: str = "the rule that played them"
) -> pd.DataFrame:
    """The rows of one protocol of a table with a ``protocol`` column (an evaluation frame by default),
    with a fresh index; ``what`` names the table and ``rerun`` what writes it, for the errors."""
    check_protocol(protocol)
    if "protocol" not in table.columns:
        raise ArtefactError(f"the {what} has no protocol column (an older run's); rerun {rerun}")
    chosen = table[table["protocol"] == protocol].reset_index(drop=True)
    if chosen.empty and len(table):
        raise ArtefactError(f"the {what} holds no {protocol} rows; rerun {rerun}")
    return chosen
