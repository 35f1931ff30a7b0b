"""Boltzmann exploration over the valid actions (paper §III-C)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qspirl.agents.exploration import boltzmann_action, draw_index


def test_boltzmann_exploration():
    rng = np.random.default_rng(0)
    q = np.array([0.0, 0.0, 5.0, 0.0, 0.0])
    draws = [boltzmann_action(q, 0.05, 0.0, [True] * 5, rng) for _ in range(200)]
    assert set(draws) == {2}  # a cold softmax is greedy
    draws = [boltzmann_action(q, 1e6, 0.0, [True] * 5, rng) for _ in range(2000)]
    assert np.bincount(draws, minlength=5).min() > 300  # a hot one is uniform
    draws = [boltzmann_action(q, 0.05, 1.0, [False, False, False, True, True], rng) for _ in range(200)]
    assert set(draws) == {3, 4}  # ε picks among valid actions only


def test_boltzmann_samples_the_valid_actions_only():
    rng = np.random.default_rng(0)
    q = np.array([9.0, 0.0, 0.0, 0.0, 0.0])
    valid = [False, True, True, True, True]
    draws = [boltzmann_action(q, 1.0, 0.0, valid, rng) for _ in range(2000)]
    assert 0 not in draws and np.bincount(draws, minlength=5)[1:].min() > 400  # uniform over the four
    draws = [boltzmann_action(q, 1.0, 0.0, valid, rng, valid_only=False) for _ in range(200)]
    assert np.mean(np.array(draws) == 0) > 0.9  # over all five the invalid best one dominates


def test_boltzmann_probabilities_by_hand():
    """softmax((1, 2)/0.5) over the two valid actions: P(second) = 1 / (1 + e^-2) = 0.8808."""
    rng = np.random.default_rng(1)
    q = np.array([5.0, 1.0, 2.0, 7.0, 7.0])
    draws = [boltzmann_action(q, 0.5, 0.0, [False, True, True, False, False], rng) for _ in range(20_000)]
    assert set(draws) == {1, 2}
    assert np.mean(np.array(draws) == 2) == pytest.approx(1 / (1 + math.exp(-2)), abs=0.01)


@settings(max_examples=300, deadline=None)
@given(
    weights=st.lists(st.floats(0, 1e3, allow_subnormal=True), min_size=1, max_size=5).filter(lambda w: sum(w) > 0),
    seed=st.integers(0, 2**32 - 1),
    draws=st.integers(1, 20),
)
def test_draw_index_is_numpys_choice(weights, seed, draws):
    """The same indices and generator state as numpy's Generator.choice on the same probabilities."""
    probs = np.asarray(weights, dtype=np.float64)
    probs /= probs.sum()
    ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
    assert [draw_index(probs, ours) for _ in range(draws)] == [
        int(numpys.choice(len(probs), p=probs)) for _ in range(draws)
    ]
    assert ours.bit_generator.state == numpys.bit_generator.state
