"""The obstacle layout of an episode, drawn from its seed (paper §III-A): the two samplers of
``EnvConfig.layout``.

``"paper"`` is the authors' procedure: rejection sampling of the static cells, then the
training-only diagonal obstacle, then the dynamic obstacles and their directions, so that seeds
2000–2099 give the paper's test layouts. ``"uniform"`` picks the static obstacles uniformly among
the free cells. Both draw from the ``numpy.random.Generator`` that :meth:`GridNavEnv.reset
<qspirl.env.grid.GridNavEnv.reset>` seeds, in a fixed order, so one seed gives one layout.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import lru_cache
from typing import NamedTuple, Protocol

import numpy as np

from ..errors import ConfigError

#: Rejection sampling gives up after this many draws per grid cell.
_DRAWS_PER_CELL = 100

Cell = tuple[int, int]


class LayoutSpec(Protocol):
    """What a sampler reads of the environment's config (:class:`~qspirl.env.grid.EnvConfig` has it all)."""

    size: int
    start: Cell
    goal: Cell
    n_static: int
    n_dynamic: int
    diagonal_prob: float


class Layout(NamedTuple):
    """One episode's obstacles; ``static`` ends with ``diagonal`` when that one is placed."""

    static: list[Cell]
    diagonal: Cell | None
    dynamic: list[Cell]
    directions: list[int]


def _draw_distinct(
    draw: Callable[[int], Iterable[Cell]], count: int, forbidden: Iterable[Cell], limit: int, what: str
) -> list[Cell]:
    """``count`` cells, in draw order, skipping forbidden and already-kept ones; ``draw(k)`` gives
    the stream's next k cells. Never draws past the ``count``-th kept cell, nor more than ``limit``."""
    taken = set(forbidden)
    kept: list[Cell] = []
    draws = 0
    while len(kept) < count:
        if draws == limit:
            raise ConfigError(
                f"placed only {len(kept)} of {count} {what} obstacles after {limit} random draws; "
                "lower env.n_static / env.n_dynamic or enlarge env.size"
            )
        batch = min(count - len(kept), limit - draws)
        draws += batch
        for cell in draw(batch):
            if cell not in taken:
                taken.add(cell)
                kept.append(cell)
    return kept


@lru_cache(maxsize=16)
def _free_cells(size: int, start: Cell, goal: Cell) -> tuple[Cell, ...]:
    """Every cell but the start and the goal, column by column."""
    return tuple((x, y) for x in range(size) for y in range(size) if (x, y) not in (start, goal))


def uniform_layout(cfg: LayoutSpec, rng: np.random.Generator, training: bool) -> Layout:
    """Static obstacles uniform over the free cells (sorted), the diagonal's two draws, then dynamic ones.

    The diagonal's two numbers are drawn in every mode, so training and test layouts of one seed
    differ only by the diagonal obstacle (unless a test layout's dynamic obstacle lands on its cell).
    """
    free = _free_cells(cfg.size, cfg.start, cfg.goal)
    picks = rng.choice(len(free), size=cfg.n_static, replace=False)
    static = [free[i] for i in sorted(picks.tolist())]
    n = int(rng.integers(1, cfg.size - 2))
    placed = rng.random() < cfg.diagonal_prob
    cell = (1 + n, 1 + n)
    diagonal = cell if training and placed and cell not in static else None
    if diagonal is not None:
        static.append(cell)

    def draw(k: int) -> list[Cell]:
        return [free[i] for i in rng.integers(len(free), size=k).tolist()]

    dynamic = _draw_distinct(draw, cfg.n_dynamic, static, _DRAWS_PER_CELL * len(free), "dynamic")
    return Layout(static, diagonal, dynamic, [int(d) for d in rng.integers(0, 4, size=cfg.n_dynamic)])


def paper_layout(cfg: LayoutSpec, rng: np.random.Generator, training: bool) -> Layout:
    """The authors' sampler of the paper's environment (§III-A): each cell is drawn x then y by
    ``rng.integers(0, g)``.

    1. static obstacles, rejecting the start, the goal and repeats; 2. if there are any, the
    diagonal offset n ~ integers(1, g − 2) and, only when start + (n, n) is a free in-grid cell,
    u ~ random(): a training env places that obstacle when u < diagonal_prob; 3. dynamic obstacles,
    rejecting the start, the goal and every static obstacle (the diagonal one included when placed);
    4. their directions ~ integers(0, 4), indices into :data:`qspirl.env.grid.DYNAMIC_DIRECTIONS`.
    """
    g = cfg.size
    limit = _DRAWS_PER_CELL * g * g
    reserved = (cfg.start, cfg.goal)

    def draw(k: int) -> Iterable[Cell]:
        # one array call gives exactly the numbers of 2k successive scalar calls x, y, x, y, …
        values = rng.integers(0, g, size=2 * k).tolist()
        return zip(values[0::2], values[1::2], strict=False)

    static = _draw_distinct(draw, cfg.n_static, reserved, limit, "static")
    diagonal = None
    if cfg.n_static > 0:
        n = int(rng.integers(1, g - 2))
        cell = (cfg.start[0] + n, cfg.start[1] + n)
        if cell[0] < g and cell[1] < g and cell not in reserved and cell not in static:
            placed = rng.random() < cfg.diagonal_prob
            if training and placed:
                diagonal = cell
                static.append(cell)
    dynamic = _draw_distinct(draw, cfg.n_dynamic, [*reserved, *static], limit, "dynamic")
    return Layout(static, diagonal, dynamic, [int(d) for d in rng.integers(0, 4, size=cfg.n_dynamic)])


#: ``EnvConfig.layout`` → sampler.
LAYOUT_SAMPLERS: dict[str, Callable[[LayoutSpec, np.random.Generator, bool], Layout]] = {
    "paper": paper_layout,
    "uniform": uniform_layout,
}

#: Layout samplers (``EnvConfig.layout``): the authors' procedure, or uniform over free cells.
LAYOUTS: tuple[str, ...] = tuple(LAYOUT_SAMPLERS)
