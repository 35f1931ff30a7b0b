"""The DQN learner of the four network agents (paper §III-C): online and target networks, replay,
Adam, Huber loss, gradient clipping.

One environment step of the run (:func:`qspirl.training.trainer._run_episode`) acts, steps the environment,
then calls, in CleanRL's ``dqn.py`` order, :meth:`DQNLearner.store` (the transition into the
replay buffer), :meth:`DQNLearner.update` (past ``learning_starts``, one gradient step towards a
target computed under ``torch.no_grad()``) and :meth:`DQNLearner.sync` (the target network every
``target_sync`` steps).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from ..agents.networks import build_network
from ..agents.replay import Observation, ReplayBuffer
from ..env import state as state_codec
from .config import TrainConfig, run_streams


def _torch_generator(sequence: np.random.SeedSequence) -> torch.Generator:
    """A torch generator seeded from a SeedSequence (torch takes one 64-bit seed)."""
    return torch.Generator().manual_seed(int(sequence.generate_state(1, dtype=np.uint64)[0]))


class DQNLearner:
    """Online and target networks, replay, Adam, Huber loss, gradient clipping (paper §III-C).

    A spiking agent with ``spike_replay: stored`` draws one Poisson spike train per visited state
    (:meth:`observe`), acts on it and replays that same train in every later update; with ``fresh``
    every forward pass draws anew from the state index. The replay sampler and the spikes draw
    from the run's streams (:func:`qspirl.training.config.run_streams`); the initialisation from
    torch's global generator seeded with the run seed.
    """

    def __init__(self, agent: str, hparams: Mapping[str, Any], config: TrainConfig, seed: int) -> None:
        self.config = config
        streams = run_streams(seed)
        torch.manual_seed(seed)
        self.online = build_network(agent, hparams)
        self.target = build_network(agent, hparams)
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.lr)
        self.stored = self.online.is_spiking and config.spike_replay == "stored"
        self.buffer = ReplayBuffer(config.buffer_size, self.online.hparams.num_steps if self.stored else None)
        self.spikes = _torch_generator(streams["spikes"])
        self.sampler = np.random.default_rng(streams["replay"])
        self.one_hot = torch.from_numpy(np.array(state_codec.one_hot_table()))
        self.steps = 0

    def observe(self, state_index: int) -> Observation:
        if not self.stored:
            return Observation(state_index)
        with torch.inference_mode():
            spikes = self.online.encode(self.one_hot[[state_index]], self.spikes)[:, 0]
        return Observation(state_index, spikes.numpy().astype(bool))

    def q_values(self, state: Observation) -> np.ndarray:
        with torch.inference_mode():  # lighter than no_grad for the many small ops of one state
            if self.stored:
                return self.online.forward_spikes(torch.from_numpy(state.spikes)[:, None])[0].numpy()
            return self._forward(self.online, np.array([state.index]))[0].numpy()

    def store(self, state: Observation, action: int, reward: float, next_state: Observation, done: bool) -> None:
        """The transition (with its two spike trains, when stored) into the replay buffer; counts a step."""
        self.buffer.add(state, action, reward, next_state, done)
        self.steps += 1

    def update(self) -> float | None:
        """Past ``learning_starts``, one gradient step on a uniform batch; its loss, else None."""
        if self.steps <= self.config.learning_starts or self.buffer.size < self.config.batch_size:
            return None
        return self._update(self.buffer.sample(self.config.batch_size, self.sampler))

    def sync(self) -> None:
        """The online weights into the target network every ``target_sync`` steps."""
        if self.steps % self.config.target_sync == 0:
            self.target.load_state_dict(self.online.state_dict())

    def _forward(self, network: torch.nn.Module, states: np.ndarray, spikes: np.ndarray | None = None) -> torch.Tensor:
        """Q-values of a batch: from its stored spike trains (B, T, 29) if given, else its state indices."""
        if spikes is not None:
            return network.forward_spikes(torch.from_numpy(spikes).transpose(0, 1))
        x = self.one_hot[torch.from_numpy(states.astype(np.int64))]
        return network(x, generator=self.spikes)

    def _update(self, batch: Mapping[str, np.ndarray]) -> float:
        """One gradient step: Huber(Q(s,a), r + γ(1−d)·max_a' Q_target(s', a')).

        The target is computed first (with ``fresh`` spikes it draws before the online pass).
        """
        with torch.no_grad():
            next_q = self._forward(self.target, batch["next_states"], batch.get("next_spikes")).max(dim=1).values
            not_done = 1 - torch.from_numpy(batch["dones"])
            targets = torch.from_numpy(batch["rewards"]) + self.config.gamma * not_done * next_q
        q = self._forward(self.online, batch["states"], batch.get("spikes"))
        q = q.gather(1, torch.from_numpy(batch["actions"])[:, None])[:, 0]
        loss = F.smooth_l1_loss(q, targets)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.online.parameters(), self.config.grad_clip)
        self.optimizer.step()
        return loss.item()

    def state_dict(self) -> dict[str, Any]:
        return {
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            "spikes": self.spikes.get_state(),
            "sampler": self.sampler.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "steps": self.steps,
        }

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        self.online.load_state_dict(data["online"])
        self.target.load_state_dict(data["target"])
        self.optimizer.load_state_dict(data["optimizer"])
        self.buffer.load_state_dict(data["buffer"])
        self.spikes.set_state(data["spikes"])
        self.sampler.bit_generator.state = data["sampler"]
        torch.set_rng_state(data["torch_rng"])
        self.steps = data["steps"]

    def model_payload(self) -> dict[str, Any]:
        return {"state_dict": self.online.state_dict()}
