"""The Q-table agent's learner (paper §III-B): Q ∈ R^{2560×5}, zero-initialised, one TD(0) step per
environment step with step size ``train.tabular_lr`` (the paper's learning rate, as in the authors'
code). It explores like the networks (:mod:`qspirl.exploration`) and has no replay and no target.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from . import state as state_codec
from .names import NUM_ACTIONS
from .replay import Observation
from .train_config import TrainConfig


class TabularLearner:
    """Q ∈ R^{2560×5}, zero-initialised, TD(0) with step size ``tabular_lr``."""

    def __init__(self, config: TrainConfig) -> None:
        self.config = config
        self.table = np.zeros((state_codec.NUM_STATES, NUM_ACTIONS), dtype=np.float64)

    def observe(self, state_index: int) -> Observation:
        return Observation(state_index)

    def q_values(self, state: Observation) -> np.ndarray:
        return self.table[state.index]

    def learn(self, state: Observation, action: int, reward: float, next_state: Observation, done: bool) -> None:
        """One TD(0) step: Q(s,a) ← Q(s,a) + α·(r + γ(1−d)·max_a' Q(s',a') − Q(s,a))."""
        s, s_next = state.index, next_state.index
        target = reward if done else reward + self.config.gamma * self.table[s_next].max()
        self.table[s, action] += self.config.tabular_lr * (target - self.table[s, action])
        return None

    def state_dict(self) -> dict[str, Any]:
        return {"table": self.table.copy()}

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        self.table[:] = data["table"]

    def model_payload(self) -> dict[str, Any]:
        """The table as a tensor, for ``model.pt``."""
        return {"table": torch.from_numpy(self.table.copy())}
