"""Tests of the Poisson spike encoder (paper §III-B): the probability, its sampling, reproducibility."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from qspirl.agents.encoding import StateSpikes, poisson_encode, spike_probability
from qspirl.env.state import one_hot_table


def generator(seed: int) -> torch.Generator:
    """A fresh CPU generator."""
    return torch.Generator().manual_seed(seed)


def test_probability_by_hand():
    x = torch.tensor([0.0, 0.5, 1.0, 1.0])
    # f_max * x * dt = 0, 0.5, 1, 1 for f_max = 100, dt = 0.01
    expected = [0.0, 1 - math.exp(-0.5), 1 - math.exp(-1.0), 1 - math.exp(-1.0)]
    assert spike_probability(x, 100.0, 0.01).tolist() == pytest.approx(expected, abs=1e-7)
    assert spike_probability(torch.tensor(1.0), 20.0, 0.05).item() == pytest.approx(0.6321205588, abs=1e-7)
    assert spike_probability(torch.tensor(1.0), 200.0, 0.2).item() == 1.0  # 1 − e^−40 rounds to 1


def test_shape_dtype_and_values():
    x = torch.tensor(one_hot_table()[:6])
    spikes = poisson_encode(x, 100.0, 0.01, 7, generator(0))
    assert spikes.shape == (7, 6, 29)
    assert spikes.dtype == torch.float32
    assert set(spikes.unique().tolist()) <= {0.0, 1.0}
    x64 = x.double()
    assert poisson_encode(x64, 100.0, 0.01, 3, generator(0)).dtype == torch.float64


def test_empirical_rates_match_probability():
    levels = torch.tensor([0.0, 0.05, 0.2, 0.5, 0.8, 1.0])
    x = levels.repeat(40, 1)  # (40, 6)
    f_max, dt, steps = 20.0, 0.1, 500
    spikes = poisson_encode(x, f_max, dt, steps, generator(1))
    rates = spikes.mean(dim=(0, 1))
    p = 1 - torch.exp(-f_max * levels * dt)
    n = steps * x.shape[0]
    tolerance = 5 * torch.sqrt(p * (1 - p) / n) + 1e-9  # five standard errors
    assert torch.all((rates - p).abs() <= tolerance), (rates, p)


def test_steps_are_independent():
    x = torch.full((2000, 1), 0.5)
    spikes = poisson_encode(x, 10.0, 0.1, 2, generator(2))[:, :, 0]  # p = 1 − e^−0.5 ≈ 0.39
    p = float(spike_probability(torch.tensor(0.5), 10.0, 0.1))
    both = (spikes[0] * spikes[1]).mean().item()
    assert both == pytest.approx(p * p, abs=5 * math.sqrt(p * p * (1 - p * p) / 2000))


def test_same_seed_same_spikes_other_seed_other_spikes():
    x = torch.tensor(one_hot_table()[::97])
    a = poisson_encode(x, 20.0, 0.05, 10, generator(7))
    b = poisson_encode(x, 20.0, 0.05, 10, generator(7))
    c = poisson_encode(x, 20.0, 0.05, 10, generator(8))
    assert torch.equal(a, b)
    assert not torch.equal(a, c)


def test_global_rng_untouched():
    state = torch.random.get_rng_state()
    poisson_encode(torch.ones(3, 29), 100.0, 0.1, 5, generator(0))
    assert torch.equal(torch.random.get_rng_state(), state)


def test_saturated_channels_spike_every_step():
    x = torch.tensor(one_hot_table()[:50])
    spikes = poisson_encode(x, 200.0, 0.2, 30, generator(3))  # p = 1 − e^−40 = 1 in float32
    assert torch.equal(spikes, x.expand(30, -1, -1))


@settings(max_examples=40, deadline=None)
@given(
    rows=st.lists(st.integers(0, 2559), min_size=1, max_size=16),
    f_max=st.sampled_from([20.0, 100.0, 200.0, 1e6]),
    dt=st.sampled_from([0.01, 0.05, 0.1, 0.2]),
    steps=st.integers(1, 30),
    seed=st.integers(0, 2**31 - 1),
)
def test_zero_inputs_never_spike(rows, f_max, dt, steps, seed):
    x = torch.tensor(one_hot_table()[np.array(rows)])
    spikes = poisson_encode(x, f_max, dt, steps, generator(seed))
    assert torch.all(spikes[:, x == 0] == 0)
    assert spikes.sum(dim=2).max() <= 4  # at most the four active channels of a one-hot state


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"generator": None}, "explicit torch.Generator"),
        ({"generator": 0}, "explicit torch.Generator"),
        ({"num_steps": 0}, "num_steps"),
        ({"num_steps": 2.0}, "num_steps"),
        ({"dt": 0.0}, "dt > 0"),
        ({"f_max": -1.0}, "f_max >= 0"),
        ({"x": -torch.ones(2, 29)}, "non-negative"),
        ({"x": torch.ones(29)}, "(batch, channels)"),
        ({"x": torch.ones(2, 29, dtype=torch.int64)}, "floating"),
    ],
)
def test_bad_arguments_are_refused(kwargs, message):
    args = {"x": torch.ones(2, 29), "f_max": 100.0, "dt": 0.1, "num_steps": 5, "generator": generator(0)}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        poisson_encode(**args)


@settings(max_examples=30, deadline=None)
@given(
    visits=st.lists(st.integers(0, 2559), min_size=1, max_size=40),
    f_max=st.sampled_from([0.0, 1e-30, 20.0, 100.0, 200.0]),
    dt=st.sampled_from([0.01, 0.05, 0.1, 0.2]),
    steps=st.integers(1, 30),
    seed=st.integers(0, 2**31 - 1),
)
def test_state_spikes_draw_what_poisson_encode_draws(visits, f_max, dt, steps, seed):
    """The training loop's per-state trains are poisson_encode's on the state's row: the same spikes
    and the generator left in the same state, for states visited again and for no-spike rates."""
    table = torch.tensor(one_hot_table())
    encoder, ours, theirs = StateSpikes(table, f_max, dt, steps), generator(seed), generator(seed)
    for index in visits:
        expected = poisson_encode(table[[index]], f_max, dt, steps, theirs)[:, 0].numpy().astype(bool)
        np.testing.assert_array_equal(encoder(index, ours), expected)
    assert torch.equal(ours.get_state(), theirs.get_state())


def test_state_spikes_refuse_bad_rates_and_a_missing_generator():
    table = torch.tensor(one_hot_table())
    with pytest.raises(ValueError, match="dt > 0"):
        StateSpikes(table, 100.0, 0.0, 5)(0, generator(0))
    with pytest.raises(ValueError, match="explicit torch.Generator"):
        StateSpikes(table, 100.0, 0.1, 5)(0, None)
