"""The Q-table agent's learner (paper §III-B): Q ∈ R^{2560×5}, zero-initialised, one TD(0) step per
environment step with step size ``train.tabular_lr`` (the paper's learning rate, as in the authors'
code). It explores like the networks (:mod:`qspirl.agents.exploration`); its replay is the latest transition
only, and it has no target.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from ..agents.replay import Observation
from ..constants import NUM_ACTIONS
from ..env import state as state_codec
from .config import TrainConfig


class TabularLearner:
    """Q ∈ R^{2560×5}, zero-initialised, TD(0) with step size ``tabular_lr``."""

    def __init__(self, config: TrainConfig) -> None:
        self.config = config
        self.table = np.zeros((state_codec.NUM_STATES, NUM_ACTIONS), dtype=np.float64)
        self.transition: tuple[int, int, float, int, bool] | None = None

    def observe(self, state_index: int) -> Observation:
        return Observation(state_index)

    def q_values(self, state: Observation) -> np.ndarray:
        return self.table[state.index]

    def store(self, state: Observation, action: int, reward: float, next_state: Observation, done: bool) -> None:
        """Keep the transition for :meth:`update` (the table learns from each transition once)."""
        self.transition = (state.index, action, reward, next_state.index, done)

    def update(self) -> None:
        """One TD(0) step on the stored transition: Q(s,a) ← Q(s,a) + α·(r + γ(1−d)·max_a' Q(s',a') − Q(s,a))."""
        if self.transition is None:
            return None
        s, action, reward, s_next, done = self.transition
        self.transition = None
        target = reward if done else reward + self.config.gamma * self.table[s_next].max()
        self.table[s, action] += self.config.tabular_lr * (target - self.table[s, action])
        return None

    def sync(self) -> None:
        """No target table: nothing to copy."""

    def state_dict(self) -> dict[str, Any]:
        return {"table": self.table.copy()}

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        self.table[:] = data["table"]

    def model_payload(self) -> dict[str, Any]:
        """The table as a tensor, for ``model.pt``."""
        return {"table": torch.from_numpy(self.table.copy())}
