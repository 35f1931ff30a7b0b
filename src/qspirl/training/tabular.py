"""The Q-table agent's learner (paper §III-B) for a bundle of K runs: each run's Q ∈ R^{2560×5},
zero-initialised, one TD(0) step per environment step with step size ``train.tabular_lr`` (the
paper's learning rate, as in the authors' code). It explores like the networks
(:mod:`qspirl.agents.exploration`); its replay is the latest transition only, and it has no target.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from ..agents.replay import Observation
from ..constants import NUM_ACTIONS
from ..env import state as state_codec
from .config import TrainConfig
from .dqn import Transition


class TabularLearner:
    """K tables Q ∈ R^{2560×5}, zero-initialised, TD(0) with step size ``tabular_lr``."""

    def __init__(self, config: TrainConfig, runs: int = 1) -> None:
        self.config = config
        self.tables = np.zeros((runs, state_codec.NUM_STATES, NUM_ACTIONS), dtype=np.float64)
        self.transitions: Sequence[Transition] = ()

    def __len__(self) -> int:
        return len(self.tables)

    def observe(self, positions: Sequence[int], state_indices: Sequence[int]) -> list[Observation]:
        return [Observation(int(index)) for index in state_indices]

    def q_values(self, observations: Sequence[Observation]) -> np.ndarray:
        return self.tables[np.arange(len(self.tables)), [o.index for o in observations]]

    def store(self, transitions: Sequence[Transition]) -> None:
        """Keep each run's transition for :meth:`update` (a table learns from each transition once)."""
        self.transitions = transitions

    def update(self) -> None:
        """One TD(0) step per run on its transition: Q(s,a) ← Q(s,a) + α·(r + γ(1−d)·max_a' Q(s',a') − Q(s,a))."""
        if not self.transitions:
            return None
        for table, (state, action, reward, next_state, done) in zip(self.tables, self.transitions, strict=True):
            target = reward if done else reward + self.config.gamma * table[next_state.index].max()
            table[state.index, action] += self.config.tabular_lr * (target - table[state.index, action])
        self.transitions = ()
        return None

    def sync(self) -> None:
        """No target table: nothing to copy."""

    def keep(self, positions: Sequence[int]) -> None:
        """Keep only the runs at ``positions``."""
        self.tables = self.tables[list(positions)]

    def state_dict(self) -> dict[str, Any]:
        return {"tables": self.tables.copy()}

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        self.tables = data["tables"].copy()

    def model_payload(self, position: int) -> dict[str, Any]:
        """The run's table as a tensor, for ``model.pt``."""
        return {"table": torch.from_numpy(self.tables[position].copy())}
