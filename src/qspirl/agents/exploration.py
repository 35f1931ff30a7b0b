"""Boltzmann exploration (paper §III-C), the same for every agent: the temperature schedule and the
draw of one action.

With probability ε a uniformly random valid action, else a draw from softmax(Q/τ) with
τ = max(τ_min, τ0·λ^t), over the valid actions (the authors' code) or over all five. Light (numpy
only): the training configuration takes its schedule's choices from here.
"""

from __future__ import annotations

import numpy as np

from ..constants import NUM_ACTIONS

#: What t counts in τ0·λ^t (``train.tau_schedule``; the first is the default): the run's environment
#: steps (the authors' code) or its episodes.
TAU_SCHEDULES: tuple[str, ...] = ("per_step", "per_episode")


def decayed_temperature(tau0: float, tau_decay: float, tau_min: float, t: int) -> float:
    """The Boltzmann temperature max(τ_min, τ0·λ^t)."""
    return max(tau_min, tau0 * tau_decay**t)


def boltzmann_action(
    q_values: np.ndarray,
    temperature: float,
    epsilon: float,
    valid: list[bool],
    rng: np.random.Generator,
    valid_only: bool = True,
) -> int:
    """With probability ε a uniformly random valid action, else a draw from softmax(Q/τ) over the valid
    actions (``valid_only``, the authors' code) or over all five (paper §III-C)."""
    choices = [a for a, ok in enumerate(valid) if ok] or list(range(NUM_ACTIONS))
    if rng.random() < epsilon:
        return int(choices[int(rng.integers(len(choices)))])
    if not valid_only:
        choices = list(range(NUM_ACTIONS))
    logits = np.asarray(q_values, dtype=np.float64)[choices] / temperature
    probs = np.exp(logits - logits.max())
    probs /= probs.sum()
    return int(choices[draw_index(probs, rng)])


def draw_index(probs: np.ndarray, rng: np.random.Generator) -> int:
    """``rng.choice(len(probs), p=probs)``: numpy's own steps for one draw with replacement (the cdf,
    divided by its last entry, one uniform, the first entry above it), without its checks of ``p``,
    which took more than half of a Boltzmann draw. The same index and generator state as numpy's
    (tests/unit/agents/test_exploration.py checks it against ``Generator.choice``)."""
    cdf = probs.cumsum()
    cdf /= cdf[-1]
    return int(cdf.searchsorted(rng.random(), side="right"))
