"""The state codec: tuple ↔ index ↔ one-hot, and the canonical enumeration."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from qspirl.env import state

states = st.tuples(st.integers(1, 8), st.integers(0, 4), st.integers(1, 8), st.integers(1, 8))


def test_sizes_match_the_paper():
    assert state.NUM_STATES == 2560
    assert state.ONE_HOT_DIM == 29


def test_hand_checked_indices():
    assert state.to_index((1, 0, 1, 1)) == 0
    assert state.to_index((1, 0, 1, 2)) == 1
    assert state.to_index((1, 0, 2, 1)) == 8
    assert state.to_index((1, 1, 1, 1)) == 64
    assert state.to_index((2, 0, 1, 1)) == 320
    assert state.to_index((8, 4, 8, 8)) == 2559


def test_hand_checked_one_hot():
    vector = state.one_hot((3, 0, 8, 2))
    expected = np.zeros(29, dtype=np.float32)
    expected[[2, 8 + 0, 13 + 7, 21 + 1]] = 1
    np.testing.assert_array_equal(vector, expected)


@given(states)
def test_index_tuple_one_hot_bijective(s):
    index = state.to_index(s)
    assert 0 <= index < state.NUM_STATES
    assert state.from_index(index) == s
    vector = state.one_hot(s)
    assert vector.sum() == 4
    assert state.from_one_hot(vector) == s
    np.testing.assert_array_equal(state.one_hot_table()[index], vector)


def test_enumeration_is_canonical_and_complete():
    every = state.all_states()
    assert len(set(every)) == state.NUM_STATES
    assert [state.to_index(s) for s in every] == list(range(state.NUM_STATES))
    table = state.one_hot_table()
    assert table.shape == (2560, 29) and not table.flags.writeable
    assert len({row.tobytes() for row in table}) == 2560


@pytest.mark.parametrize("bad", [(0, 0, 1, 1), (1, 5, 1, 1), (1, 0, 9, 1), (1, 0, 1, 0)])
def test_out_of_range_components_are_named(bad):
    with pytest.raises(ValueError, match="outside"):
        state.validate(bad)


def test_bad_index_and_one_hot_raise():
    with pytest.raises(ValueError):
        state.from_index(2560)
    with pytest.raises(ValueError):
        state.from_one_hot(np.zeros(29))
