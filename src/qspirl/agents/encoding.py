"""Poisson spike encoder (paper §III-B): one-hot states -> spike trains over T steps.

Channel j spikes independently at each of the T steps with probability
p_j = 1 − exp(−f_max · x_j · Δt), so an inactive channel (x_j = 0) never spikes, and uniforms are
drawn for the active channels only (in row-major order of (batch, channel), T at a time): 4 of
the 29 channels of a one-hot state, the same distribution. Sampling always
uses an explicit ``torch.Generator``: the Q-table conversion (paper §III-D) draws one recorded
realisation per state, which is only reproducible if no hidden global RNG is involved.
"""

from __future__ import annotations

import numpy as np
import torch


def spike_probability(x: torch.Tensor, f_max: float, dt: float) -> torch.Tensor:
    """p = 1 − exp(−f_max · x · Δt), elementwise, in x's dtype."""
    return -torch.expm1(-f_max * dt * x)


def check_generator(generator: object, who: str) -> torch.Generator:
    """Return ``generator`` or raise ValueError explaining that an explicit one is required."""
    if not isinstance(generator, torch.Generator):
        raise ValueError(
            f"{who} needs an explicit torch.Generator so that its spike trains are reproducible; "
            f"pass generator=torch.Generator().manual_seed(seed), got {generator!r}"
        )
    return generator


def check_rates(x: torch.Tensor, f_max: float, dt: float, num_steps: int) -> None:
    """Raise ValueError unless x is a non-negative floating (batch, channels) tensor and f_max ≥ 0,
    Δt > 0 and T a positive int."""
    if x.ndim != 2 or not x.is_floating_point():
        raise ValueError(f"x must be a floating (batch, channels) tensor, got {x.dtype} of shape {tuple(x.shape)}")
    if not (f_max >= 0 and dt > 0):
        raise ValueError(f"need f_max >= 0 and dt > 0, got f_max={f_max}, dt={dt}")
    if isinstance(num_steps, bool) or not isinstance(num_steps, int) or num_steps < 1:
        raise ValueError(f"num_steps must be a positive int, got {num_steps!r}")
    if bool((x < 0).any()):
        raise ValueError("x must be non-negative: it is a rate fraction in [0, 1] (a one-hot state)")


def poisson_encode(
    x: torch.Tensor, f_max: float, dt: float, num_steps: int, generator: torch.Generator
) -> torch.Tensor:
    """Spike trains (T, B, D) of 0.0/1.0 in x's dtype for rates x (B, D) in [0, 1]."""
    check_generator(generator, "poisson_encode")
    check_rates(x, f_max, dt, num_steps)
    p = spike_probability(x, f_max, dt)
    spikes = torch.zeros((num_steps, *x.shape), dtype=x.dtype, device=x.device)
    active = p > 0  # inactive channels never spike: draw only for the others (4 of 29 in a state)
    n_active = int(active.sum())
    if n_active:
        uniform = torch.rand((num_steps, n_active), generator=generator, dtype=x.dtype, device=x.device)
        spikes[:, active] = (uniform < p[active]).to(x.dtype)
    return spikes


class StateSpikes:
    """One run's spike trains of single states, drawn as :func:`poisson_encode` draws them for that
    state's row of ``table`` (the same uniforms from the same generator, the same bits), for the
    training loop's one train per visited state: each state's active channels and their
    probabilities are computed once, on first visit, instead of the whole row's arithmetic and
    checks at every step."""

    def __init__(self, table: torch.Tensor, f_max: float, dt: float, num_steps: int) -> None:
        self.table, self.f_max, self.dt, self.num_steps = table, f_max, dt, num_steps
        self._active: dict[int, tuple[np.ndarray, torch.Tensor]] = {}

    def __call__(self, index: int, generator: torch.Generator) -> np.ndarray:
        """Spike train (T, D) of booleans of state ``index``, from ``generator``."""
        check_generator(generator, "StateSpikes")
        channels, p = self._active.get(index) or self._prepare(index)
        spikes = np.zeros((self.num_steps, self.table.shape[1]), dtype=bool)
        if len(channels):
            uniform = torch.rand((self.num_steps, len(channels)), generator=generator, dtype=self.table.dtype)
            spikes[:, channels] = (uniform < p).numpy()
        return spikes

    def _prepare(self, index: int) -> tuple[np.ndarray, torch.Tensor]:
        """State ``index``'s active channels and their probabilities, computed as poisson_encode does on its row."""
        row = self.table[[index]]
        check_rates(row, self.f_max, self.dt, self.num_steps)
        p = spike_probability(row, self.f_max, self.dt)[0]
        active = p > 0
        self._active[index] = (torch.nonzero(active)[:, 0].numpy(), p[active])
        return self._active[index]
