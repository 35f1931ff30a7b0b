"""The DQN agents' replay buffer (paper §III-C) and what it stores of a visited state.

Transitions are stored as state indices; a spiking agent that replays stored spikes
(``train.spike_replay: stored``) also stores each state's one spike train, bit-packed over the 29
channels (T·4 bytes a state), so that every update sees the train the agent acted on.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from ..env import state as state_codec


class Observation(NamedTuple):
    """A visited state: its index and, for agents that replay stored spikes, its one spike train (T, 29)."""

    index: int
    spikes: np.ndarray | None = None


class ReplayBuffer:
    """Ring buffer of transitions stored as state indices, with each state's spike train when the
    agent replays stored spikes (bit-packed over the 29 channels: T·4 bytes a state)."""

    FIELDS = ("states", "actions", "rewards", "next_states", "dones")
    SPIKE_FIELDS = ("spikes", "next_spikes")

    def __init__(self, capacity: int, spike_steps: int | None = None) -> None:
        self.capacity = capacity
        self.states = np.zeros(capacity, dtype=np.int16)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.next_states = np.zeros(capacity, dtype=np.int16)
        self.dones = np.zeros(capacity, dtype=np.float32)
        self.fields = self.FIELDS
        if spike_steps is not None:
            packed = (capacity, spike_steps, -(-state_codec.ONE_HOT_DIM // 8))
            self.spikes = np.zeros(packed, dtype=np.uint8)
            self.next_spikes = np.zeros(packed, dtype=np.uint8)
            self.fields = self.FIELDS + self.SPIKE_FIELDS
        self.size = 0
        self.position = 0

    def add(self, state: Observation, action: int, reward: float, next_state: Observation, done: bool) -> None:
        """Store one transition, overwriting the oldest when full."""
        i = self.position
        self.states[i], self.actions[i], self.rewards[i] = state.index, action, reward
        self.next_states[i], self.dones[i] = next_state.index, float(done)
        if state.spikes is not None:
            self.spikes[i], self.next_spikes[i] = _pack(state.spikes), _pack(next_state.spikes)
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Uniform sample with replacement; spike trains unpacked time-major, (T, B, 29) booleans: the
        layout the spiking layers take, so that converting them to floats is one contiguous pass."""
        idx = rng.integers(0, self.size, size=batch_size)
        batch = {name: getattr(self, name)[idx] for name in self.fields}
        for name in self.SPIKE_FIELDS:
            if name in batch:
                unpacked = np.unpackbits(batch[name].transpose(1, 0, 2), axis=-1, count=state_codec.ONE_HOT_DIM)
                batch[name] = unpacked.view(bool)
        return batch

    def state_dict(self) -> dict[str, Any]:
        n = self.size
        arrays = {k: getattr(self, k)[:n].copy() for k in self.fields}
        return {**arrays, "size": n, "position": self.position, "capacity": self.capacity}

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        n = data["size"]
        for key in self.fields:
            getattr(self, key)[:n] = data[key]
        self.size, self.position = n, data["position"]


def _pack(spikes: np.ndarray) -> np.ndarray:
    """(T, 29) booleans → (T, 4) bytes."""
    return np.packbits(spikes, axis=-1)
