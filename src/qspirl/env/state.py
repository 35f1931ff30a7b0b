"""The discrete state s = (R_o, D_o, R_T, A): tuple <-> index 0..2559 <-> 29-dim one-hot.

This module is the only place that knows the encoding; training, Q-table conversion and
evaluation all go through it, so the 2560 states are enumerated in one canonical order.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: Sizes of the four components: R_o in 1..8, D_o in 0..4, R_T in 1..8, A in 1..8.
COMPONENT_SIZES: tuple[int, int, int, int] = (8, 5, 8, 8)
#: Smallest value of each component (D_o starts at 0, the others at 1).
COMPONENT_LOWS: tuple[int, int, int, int] = (1, 0, 1, 1)
NUM_STATES: int = 8 * 5 * 8 * 8
ONE_HOT_DIM: int = sum(COMPONENT_SIZES)


class State(NamedTuple):
    """One discrete observation: obstacle sector, dynamic-obstacle direction, goal sector, angle bin."""

    obstacle_sector: int
    obstacle_motion: int
    goal_sector: int
    angle_bin: int


def validate(state: tuple[int, int, int, int]) -> None:
    """Raise ValueError naming the component that is out of range."""
    names = State._fields
    for name, value, low, size in zip(names, state, COMPONENT_LOWS, COMPONENT_SIZES, strict=True):
        if not low <= value < low + size:
            raise ValueError(f"state component {name}={value} is outside {low}..{low + size - 1}")


def to_index(state: tuple[int, int, int, int]) -> int:
    """Mixed-radix index, R_o most significant: ((R_o-1)*5 + D_o)*64 + (R_T-1)*8 + (A-1)."""
    r_o, d_o, r_t, a = state
    return (((r_o - 1) * 5 + d_o) * 8 + (r_t - 1)) * 8 + (a - 1)


def from_index(index: int) -> State:
    """Inverse of :func:`to_index`."""
    if not 0 <= index < NUM_STATES:
        raise ValueError(f"state index {index} is outside 0..{NUM_STATES - 1}")
    rest, a = divmod(index, 8)
    rest, r_t = divmod(rest, 8)
    r_o, d_o = divmod(rest, 5)
    return State(r_o + 1, d_o, r_t + 1, a + 1)


def one_hot(state: tuple[int, int, int, int]) -> np.ndarray:
    """The 29-dim float32 vector: one-hot blocks of sizes 8, 5, 8, 8 concatenated."""
    vector = np.zeros(ONE_HOT_DIM, dtype=np.float32)
    offset = 0
    for value, low, size in zip(state, COMPONENT_LOWS, COMPONENT_SIZES, strict=True):
        vector[offset + value - low] = 1.0
        offset += size
    return vector


def from_one_hot(vector: np.ndarray) -> State:
    """Inverse of :func:`one_hot`; raises ValueError unless each block has exactly one 1."""
    values = []
    offset = 0
    for low, size in zip(COMPONENT_LOWS, COMPONENT_SIZES, strict=True):
        block = np.asarray(vector[offset : offset + size])
        if block.sum() != 1 or np.count_nonzero(block) != 1:
            raise ValueError(f"one-hot block at offset {offset} is not a single 1: {block}")
        values.append(int(np.argmax(block)) + low)
        offset += size
    return State(*values)


def all_states() -> list[State]:
    """Every state, in canonical index order (position i holds the state of index i)."""
    return [from_index(i) for i in range(NUM_STATES)]


_ONE_HOT_TABLE = np.stack([one_hot(s) for s in all_states()])
_ONE_HOT_TABLE.setflags(write=False)


def one_hot_table() -> np.ndarray:
    """The (2560, 29) read-only matrix whose row i is the one-hot vector of state index i."""
    return _ONE_HOT_TABLE
