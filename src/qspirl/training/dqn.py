"""The DQN learner of the four network agents (paper §III-C) for a bundle of K runs: online and
target networks, replay, Adam, Huber loss, gradient clipping, each run's own.

One environment step of the bundle (:func:`qspirl.training.trainer.train_bundle`) acts for every run
with one forward pass of the stacked networks (:mod:`qspirl.agents.stacked`), steps each run's
environment, then calls, in CleanRL's ``dqn.py`` order, :meth:`DQNLearner.store` (each run's
transition into its replay buffer), :meth:`DQNLearner.update` (past ``learning_starts``, one
gradient step of every run towards targets computed under ``torch.no_grad()``) and
:meth:`DQNLearner.sync` (the target networks every ``target_sync`` steps). The runs' losses are
summed, so one backward pass gives each run the gradient of its own loss; clipping is per run, and
Adam's update is elementwise, so one optimiser over the stacked parameters is K optimisers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from ..agents.encoding import StateSpikes
from ..agents.networks import build_network
from ..agents.replay import Observation, ReplayBuffer
from ..agents.stacked import StackedNetwork
from ..env import state as state_codec
from .config import TrainConfig, run_streams

#: ``clip_grad_norm_``'s guard against a zero norm, kept so that clipping is torch's own formula.
CLIP_EPS: float = 1e-6

Transition = tuple[Observation, int, float, Observation, bool]


def _torch_generator(sequence: np.random.SeedSequence) -> torch.Generator:
    """A torch generator seeded from a SeedSequence (torch takes one 64-bit seed)."""
    return torch.Generator().manual_seed(int(sequence.generate_state(1, dtype=np.uint64)[0]))


def clip_per_run(grads: Sequence[torch.Tensor], max_norm: float) -> None:
    """``torch.nn.utils.clip_grad_norm_`` applied to each run (the leading axis) on its own, in place."""
    norms = torch.stack([torch.linalg.vector_norm(g.flatten(1), dim=1) for g in grads], dim=1)
    total = torch.linalg.vector_norm(norms, dim=1)
    scale = torch.clamp(max_norm / (total + CLIP_EPS), max=1.0)
    for g in grads:
        g.mul_(scale.view(-1, *([1] * (g.ndim - 1))))


class DQNLearner:
    """K runs of one network agent and shape (:func:`qspirl.training.bundles.bundle_key`) learning
    side by side, each with its own replay, random streams and optimiser state.

    Run r is initialised as its single network would be (torch's global generator seeded with its
    seed), draws its Poisson spikes and its replay batches from its own streams
    (:func:`qspirl.training.config.run_streams`), and with ``spike_replay: stored`` acts on one spike
    train per visited state and replays that train in every later update; with ``fresh`` every
    forward pass draws anew from the state index.
    """

    def __init__(
        self,
        agent: str,
        hparams: Sequence[Mapping[str, Any]],
        config: TrainConfig,
        seeds: Sequence[int],
        device: torch.device | str = "cpu",
    ) -> None:
        self.config = config
        self.device = torch.device(device)
        networks = []
        for run_hparams, seed in zip(hparams, seeds, strict=True):
            torch.manual_seed(seed)
            networks.append(build_network(agent, run_hparams))
        self.stack = StackedNetwork(networks, self.device)
        self.params = self.stack.initial_parameters()
        self.target = [p.detach().clone() for p in self.params]
        self.optimizer = torch.optim.Adam(self.params, lr=config.lr)
        self.stored = self.stack.is_spiking and config.spike_replay == "stored"
        steps = self.stack.num_steps if self.stored else None
        streams = [run_streams(seed) for seed in seeds]
        self.buffers = [ReplayBuffer(config.buffer_size, steps) for _ in seeds]
        self.spikes = [_torch_generator(s["spikes"]) for s in streams]
        self.samplers = [np.random.default_rng(s["replay"]) for s in streams]
        self.one_hot = torch.from_numpy(np.array(state_codec.one_hot_table()))
        self.encoders = [
            StateSpikes(self.one_hot, hp.f_max, hp.dt, hp.num_steps) if self.stored else None
            for hp in self.stack.hparams
        ]
        self.steps = 0

    def __len__(self) -> int:
        return len(self.buffers)

    def observe(self, positions: Sequence[int], state_indices: Sequence[int]) -> list[Observation]:
        """The observations of the runs at ``positions`` visiting ``state_indices`` (with each one's
        spike train, drawn from that run's generator, when stored)."""
        if not self.stored:
            return [Observation(int(index)) for index in state_indices]
        return [
            Observation(int(index), self.encoders[position](int(index), self.spikes[position]))
            for position, index in zip(positions, state_indices, strict=True)
        ]

    def q_values(self, observations: Sequence[Observation]) -> np.ndarray:
        """Q-values (K, 5) of every run's current state, one forward pass of the stack."""
        with torch.inference_mode():
            if self.stored:
                spikes = torch.from_numpy(np.stack([o.spikes for o in observations]))[:, :, None]  # (K, T, 1, 29)
                q = self.stack.forward_spikes(self.params, spikes.to(self.device))
            else:
                q = self._forward(self.params, np.array([[o.index] for o in observations]))
            return q[:, 0].cpu().numpy()

    def store(self, transitions: Sequence[Transition]) -> None:
        """Each run's transition (with its two spike trains, when stored) into its buffer; counts a step."""
        for buffer, transition in zip(self.buffers, transitions, strict=True):
            buffer.add(*transition)
        self.steps += 1

    def update(self) -> list[float] | None:
        """Past ``learning_starts``, one gradient step of every run on its own uniform batch; their losses."""
        if self.steps <= self.config.learning_starts or self.buffers[0].size < self.config.batch_size:
            return None
        batches = [b.sample(self.config.batch_size, rng) for b, rng in zip(self.buffers, self.samplers, strict=True)]
        batch = {name: np.stack([b[name] for b in batches]) for name in batches[0]}
        return self._update(batch)

    def sync(self) -> None:
        """Every run's online weights into its target network every ``target_sync`` steps."""
        if self.steps % self.config.target_sync == 0:
            self.target = [p.detach().clone() for p in self.params]

    def keep(self, positions: Sequence[int]) -> None:
        """Keep only the runs at ``positions``: the others have finished and leave the bundle."""
        index = torch.tensor(list(positions), dtype=torch.long, device=self.device)
        old_state = self.optimizer.state_dict()["state"]
        self.params = [p.detach()[index].clone().requires_grad_(True) for p in self.params]
        self.target = [t[index].clone() for t in self.target]
        self.optimizer = torch.optim.Adam(self.params, lr=self.config.lr)
        if old_state:
            state = {
                i: {key: value if key == "step" else value[index].clone() for key, value in entry.items()}
                for i, entry in old_state.items()
            }
            self.optimizer.load_state_dict(
                {"state": state, "param_groups": self.optimizer.state_dict()["param_groups"]}
            )
        for name in ("buffers", "spikes", "samplers", "encoders"):
            setattr(self, name, [getattr(self, name)[p] for p in positions])
        self.stack.keep(positions)

    def _forward(
        self, params: Sequence[torch.Tensor], states: np.ndarray, spikes: np.ndarray | None = None
    ) -> torch.Tensor:
        """Q-values (K, B, 5) of the runs' batches: from stored spike trains (K, T, B, 29) if given, else
        from state indices (K, B)."""
        if spikes is not None:
            return self.stack.forward_spikes(params, torch.from_numpy(spikes).to(self.device))
        x = self.one_hot[torch.from_numpy(states.astype(np.int64))].to(self.device)
        return self.stack.forward(params, x, self.spikes)

    def _update(self, batch: Mapping[str, np.ndarray]) -> list[float]:
        """One gradient step of each run: Huber(Q(s,a), r + γ(1−d)·max_a' Q_target(s', a')).

        The targets are computed first (with ``fresh`` spikes each run draws them before its online pass).
        """
        as_tensor = {
            name: torch.from_numpy(value).to(self.device) for name, value in batch.items() if "spikes" not in name
        }
        with torch.no_grad():
            next_q = self._forward(self.target, batch["next_states"], batch.get("next_spikes")).max(dim=2).values
            targets = as_tensor["rewards"] + self.config.gamma * (1 - as_tensor["dones"]) * next_q
        q = self._forward(self.params, batch["states"], batch.get("spikes"))
        q = q.gather(2, as_tensor["actions"][:, :, None])[:, :, 0]
        losses = F.smooth_l1_loss(q, targets, reduction="none").mean(dim=1)
        self.optimizer.zero_grad(set_to_none=True)
        losses.sum().backward()
        clip_per_run([p.grad for p in self.params], self.config.grad_clip)
        self.optimizer.step()
        return losses.detach().cpu().tolist()

    def state_dict(self) -> dict[str, Any]:
        return {
            "params": [p.detach().cpu().clone() for p in self.params],
            "target": [t.cpu().clone() for t in self.target],
            "optimizer": self.optimizer.state_dict(),
            "buffers": [b.state_dict() for b in self.buffers],
            "spikes": [g.get_state() for g in self.spikes],
            "samplers": [s.bit_generator.state for s in self.samplers],
            "torch_rng": torch.get_rng_state(),
            "steps": self.steps,
        }

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        with torch.no_grad():
            for param, value in zip(self.params, data["params"], strict=True):
                param.copy_(value)
        self.target = [t.to(self.device).clone() for t in data["target"]]
        self.optimizer.load_state_dict(data["optimizer"])
        for buffer, state in zip(self.buffers, data["buffers"], strict=True):
            buffer.load_state_dict(state)
        for generator, state in zip(self.spikes, data["spikes"], strict=True):
            generator.set_state(state)
        for sampler, state in zip(self.samplers, data["samplers"], strict=True):
            sampler.bit_generator.state = state
        torch.set_rng_state(data["torch_rng"])
        self.steps = data["steps"]

    def model_payload(self, position: int) -> dict[str, Any]:
        """What ``model.pt`` of the run at ``position`` stores besides its configuration."""
        return {"state_dict": self.stack.state_dict_of(self.params, position)}
