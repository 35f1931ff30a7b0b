"""The configuration of one training run: the paper's fixed hyperparameters (§III-C), the chosen
switches, and how the run is seeded.

Light (numpy, no torch): the workflow validates a configuration while it plans, and only the
training jobs import the learners (:mod:`qspirl.training.trainer`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..agents.exploration import TAU_SCHEDULES, decayed_temperature
from ..constants import TEST_SEEDS, VALIDATION_SEEDS
from ..errors import ConfigError, reject_unknown_keys

#: Choices of the switches in :class:`TrainConfig` (the first is the default).
EPISODE_SEEDS: tuple[str, ...] = ("shared", "per_run")
SPIKE_REPLAYS: tuple[str, ...] = ("stored", "fresh")
#: Where a bundle's networks train (docs/training.md): cpu, cuda, or auto (cuda when available).
DEVICES: tuple[str, ...] = ("cpu", "cuda", "auto")


@dataclass(frozen=True)
class TrainConfig:
    """The fixed hyperparameters of the paper's Table fixed_hyperparams plus the chosen ones."""

    episodes: int = 800
    gamma: float = 0.9
    buffer_size: int = 100_000
    batch_size: int = 128
    target_sync: int = 500
    lr: float = 0.005
    grad_clip: float = 1.0
    learning_starts: int = 1000
    tau0: float = 1.0
    tau_decay: float = 0.999
    tau_min: float = 0.05
    tau_schedule: str = "per_step"
    explore_valid_only: bool = True
    epsilon: float = 0.01
    tabular_lr: float = 0.005
    episode_seeds: str = "shared"
    seed_stride: int = 100_000
    spike_replay: str = "stored"
    bootstrap_on_timeout: bool = False
    checkpoint_every: int = 50
    device: str = "cpu"

    def __post_init__(self) -> None:
        for name in ("episodes", "buffer_size", "batch_size", "target_sync", "seed_stride", "checkpoint_every"):
            if getattr(self, name) < 1:
                raise ConfigError(f"train.{name}={getattr(self, name)} must be ≥ 1")
        if self.learning_starts < 0:
            raise ConfigError(f"train.learning_starts={self.learning_starts} must be ≥ 0")
        if not 0.0 <= self.epsilon <= 1.0 or not 0.0 <= self.gamma <= 1.0:
            raise ConfigError("train.epsilon and train.gamma must lie in [0, 1]")
        if self.tau_min <= 0 or self.tau0 <= 0:
            raise ConfigError("train.tau0 and train.tau_min must be > 0")
        for name, choices in (
            ("tau_schedule", TAU_SCHEDULES),
            ("episode_seeds", EPISODE_SEEDS),
            ("spike_replay", SPIKE_REPLAYS),
            ("device", DEVICES),
        ):
            if getattr(self, name) not in choices:
                raise ConfigError(
                    f"train.{name}={getattr(self, name)!r} is unknown; choose one of {', '.join(choices)}"
                )

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> TrainConfig:
        """Build from a config mapping, naming any unknown key."""
        reject_unknown_keys("train", values, {f.name for f in fields(cls)})
        return cls(**values)

    def env_seed(self, run_seed: int, episode: int) -> int:
        """Environment seed of training episode ``episode`` of run ``run_seed``.

        ``shared`` (the authors' code): seed k for episode k of every run, so runs differ only in
        their network initialisation and exploration draws; ``per_run``: ``seed_stride·r + k``.
        """
        if self.episode_seeds == "shared":
            return episode
        return self.seed_stride * run_seed + episode

    def temperature(self, episode: int, step: int) -> float:
        """Boltzmann temperature max(τ_min, τ0·λ^t), t the run's global step (1 at its first step)
        for ``per_step`` (the authors' code), or the episode index for ``per_episode``."""
        t = step if self.tau_schedule == "per_step" else episode
        return decayed_temperature(self.tau0, self.tau_decay, self.tau_min, t)

    def check_seeds(self, run_seed: int, reserved: tuple[range, ...] = (VALIDATION_SEEDS, TEST_SEEDS)) -> None:
        """Refuse a run whose training seeds would touch the validation or test seeds (by default the
        paper's, :data:`qspirl.constants.VALIDATION_SEEDS` and :data:`~qspirl.constants.TEST_SEEDS`)."""
        first, last = self.env_seed(run_seed, 0), self.env_seed(run_seed, self.episodes - 1)
        for seeds in reserved:
            if first <= seeds[-1] and seeds[0] <= last:
                raise ConfigError(
                    f"training seed {run_seed} uses environment seeds {first}..{last}, which overlap the "
                    f"reserved seeds {seeds[0]}..{seeds[-1]}; use fewer episodes or, with "
                    "train.episode_seeds: per_run, a training seed ≥ 1"
                )


def run_streams(seed: int) -> dict[str, np.random.SeedSequence]:
    """The run's independent random streams, all spawned from ``SeedSequence(seed)``: exploration
    (the training loop), replay sampling and Poisson spikes (the DQN learner)."""
    names = ("explore", "replay", "spikes")
    return dict(zip(names, np.random.SeedSequence(seed).spawn(len(names)), strict=True))
