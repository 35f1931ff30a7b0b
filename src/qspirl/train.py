"""Training: one DQN loop for the four networks and the tabular TD(0) loop, with the same exploration.

Read top to bottom like CleanRL's ``dqn.py``: every hyperparameter lives in :class:`TrainConfig`,
every random stream (exploration, replay sampling, Poisson spikes) is spawned from one
``numpy.random.SeedSequence`` of the run seed, and the whole loop state is checkpointed at episode
boundaries so that a killed run resumes to the same model, bit for bit.

The defaults follow the paper (§III-C) and, where it is silent, the authors' public training code:
Boltzmann exploration over the valid actions with a temperature decayed per environment step,
episode k of every run on environment seed k, the tabular TD step size equal to the paper's
learning rate, and spiking agents that encode each visited state once and replay that spike train.
Each of these has a switch (the README's table of choices lists them).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, Mapping, NamedTuple, Protocol

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from . import state as state_codec
from .artefacts import atomic_path, provenance, write_json, write_parquet
from .env import NUM_ACTIONS, EnvConfig, GridNavEnv
from .errors import ArtefactError, ConfigError, reject_unknown_keys
from .models import AGENTS, build_network

log = logging.getLogger(__name__)

#: Choices of the switches in :class:`TrainConfig` (the first is the default).
TAU_SCHEDULES: tuple[str, ...] = ("per_step", "per_episode")
EPISODE_SEEDS: tuple[str, ...] = ("shared", "per_run")
SPIKE_REPLAYS: tuple[str, ...] = ("stored", "fresh")
#: Environment seeds reserved for validation and test (paper §III-E); training never uses them.
VALIDATION_SEEDS = range(1000, 1100)
TEST_SEEDS = range(2000, 2100)
CHECKPOINT_NAME = "checkpoint.pt"
#: Columns of ``train_log.parquet``, one row per episode (``temperature``: at its first step).
LOG_COLUMNS = (
    "episode", "env_seed", "return", "steps", "outcome", "success", "temperature",
    "mean_loss", "total_steps", "wall_time",
)  # fmt: skip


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
        for name, choices in (("tau_schedule", TAU_SCHEDULES), ("episode_seeds", EPISODE_SEEDS),
                              ("spike_replay", SPIKE_REPLAYS)):  # fmt: skip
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
        return max(self.tau_min, self.tau0 * self.tau_decay**t)

    def check_seeds(self, run_seed: int, reserved: tuple[range, ...] = (VALIDATION_SEEDS, TEST_SEEDS)) -> None:
        """Refuse a run whose training seeds would touch the validation or test seeds."""
        first, last = self.env_seed(run_seed, 0), self.env_seed(run_seed, self.episodes - 1)
        for seeds in reserved:
            if first <= seeds[-1] and seeds[0] <= last:
                raise ConfigError(
                    f"training seed {run_seed} uses environment seeds {first}..{last}, which overlap the "
                    f"reserved seeds {seeds[0]}..{seeds[-1]}; use fewer episodes or, with "
                    "train.episode_seeds: per_run, a training seed ≥ 1"
                )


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
        """Uniform sample with replacement; spike trains unpacked to (B, T, 29) booleans."""
        idx = rng.integers(0, self.size, size=batch_size)
        batch = {name: getattr(self, name)[idx] for name in self.fields}
        for name in self.SPIKE_FIELDS:
            if name in batch:
                batch[name] = np.unpackbits(batch[name], axis=-1, count=state_codec.ONE_HOT_DIM).astype(bool)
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


class Observation(NamedTuple):
    """A visited state: its index and, for agents that replay stored spikes, its one spike train (T, 29)."""

    index: int
    spikes: np.ndarray | None = None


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
    return int(choices[int(rng.choice(len(choices), p=probs))])


def run_streams(seed: int) -> dict[str, np.random.SeedSequence]:
    """The run's independent random streams, all spawned from ``SeedSequence(seed)``."""
    names = ("explore", "replay", "spikes")
    return dict(zip(names, np.random.SeedSequence(seed).spawn(len(names)), strict=True))


def _torch_generator(sequence: np.random.SeedSequence) -> torch.Generator:
    """A torch generator seeded from a SeedSequence (torch takes one 64-bit seed)."""
    return torch.Generator().manual_seed(int(sequence.generate_state(1, dtype=np.uint64)[0]))


class Learner(Protocol):
    """What differs between the tabular and the network agents: observing, acting values and learning."""

    def observe(self, state_index: int) -> Observation:
        """The observation of a visited state (with its one spike train, if the agent stores it)."""

    def q_values(self, state: Observation) -> np.ndarray:
        """Q-values of one state, for acting."""

    def learn(
        self, state: Observation, action: int, reward: float, next_state: Observation, done: bool
    ) -> float | None:
        """Store and learn from one transition; return the loss of any gradient step taken."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume learning exactly."""

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict`."""

    def model_payload(self) -> dict[str, Any]:
        """What ``model.pt`` stores besides the run configuration."""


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
        s, s_next = state.index, next_state.index
        target = reward if done else reward + self.config.gamma * self.table[s_next].max()
        self.table[s, action] += self.config.tabular_lr * (target - self.table[s, action])
        return None

    def state_dict(self) -> dict[str, Any]:
        return {"table": self.table.copy()}

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        self.table[:] = data["table"]

    def model_payload(self) -> dict[str, Any]:
        return {"table": torch.from_numpy(self.table.copy())}


class DQNLearner:
    """Online and target networks, replay, Adam, Huber loss, gradient clipping (paper §III-C).

    A spiking agent with ``spike_replay: stored`` draws one Poisson spike train per visited state
    (:meth:`observe`), acts on it and replays that same train in every later update; with ``fresh``
    every forward pass draws anew from the state index.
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

    def learn(
        self, state: Observation, action: int, reward: float, next_state: Observation, done: bool
    ) -> float | None:
        """Store the transition; once past ``learning_starts``, one gradient step; sync the target every
        ``target_sync`` steps."""
        self.buffer.add(state, action, reward, next_state, done)
        self.steps += 1
        loss = None
        if self.steps > self.config.learning_starts and self.buffer.size >= self.config.batch_size:
            loss = self._update(self.buffer.sample(self.config.batch_size, self.sampler))
        if self.steps % self.config.target_sync == 0:
            self.target.load_state_dict(self.online.state_dict())
        return loss

    def _forward(self, network: torch.nn.Module, states: np.ndarray, spikes: np.ndarray | None = None) -> torch.Tensor:
        """Q-values of a batch: from its stored spike trains (B, T, 29) if given, else its state indices."""
        if spikes is not None:
            return network.forward_spikes(torch.from_numpy(spikes).transpose(0, 1))
        x = self.one_hot[torch.from_numpy(states.astype(np.int64))]
        return network(x, generator=self.spikes)

    def _update(self, batch: Mapping[str, np.ndarray]) -> float:
        """One gradient step: Huber(Q(s,a), r + γ(1−d)·max_a' Q_target(s', a'))."""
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


def make_learner(agent: str, hparams: Mapping[str, Any], config: TrainConfig, seed: int) -> Learner:
    """The learner of ``agent``; an unknown name is a ConfigError listing the known ones."""
    if agent not in AGENTS:
        raise ConfigError(f"agent '{agent}' is unknown; choose one of {', '.join(AGENTS)}")
    if agent == "qtable":
        if hparams:
            raise ConfigError(f"the qtable agent takes no hyperparameters; got {sorted(hparams)}")
        return TabularLearner(config)
    return DQNLearner(agent, hparams, config, seed)


@dataclass
class _Progress:
    """Loop counters that a checkpoint must restore."""

    episode: int = 0
    elapsed: float = 0.0
    total_steps: int = 0


def train(
    agent: str,
    hparams: Mapping[str, Any] | None,
    env_config: EnvConfig,
    train_config: TrainConfig,
    seed: int,
    out_dir: str | Path,
    progress: bool = False,
) -> Path:
    """Train one agent and write ``model.pt``, ``train_log.parquet`` and ``meta.json`` into ``out_dir``.

    If ``out_dir/checkpoint.pt`` exists from an interrupted run of the same configuration, training
    resumes from it. Returns the path of ``model.pt``.
    """
    hparams = dict(hparams or {})
    train_config.check_seeds(seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run_config = {
        "agent": agent,
        "hparams": hparams,
        "env": env_config.to_dict(),
        "train": asdict(train_config),
        "seed": seed,
    }
    learner = make_learner(agent, hparams, train_config, seed)
    env = GridNavEnv(env_config, training=True)
    explore = np.random.default_rng(run_streams(seed)["explore"])
    loop = _Progress()
    rows: list[dict[str, Any]] = []
    checkpoint = out_dir / CHECKPOINT_NAME
    if checkpoint.exists():
        loop, rows = _resume(checkpoint, run_config, learner, explore)
        log.info("resumed %s from episode %d", checkpoint, loop.episode)
    log.info("training %s %s on %d×%d, seed %d, %d episodes", agent, hparams, env_config.size,
             env_config.size, seed, train_config.episodes)  # fmt: skip
    recent = deque((row["success"] for row in rows[-100:]), maxlen=100)
    bar = tqdm(total=train_config.episodes, initial=loop.episode, disable=not progress, desc=f"{agent}", unit="ep")
    started = time.perf_counter() - loop.elapsed
    while loop.episode < train_config.episodes:
        row = _run_episode(env, learner, train_config, seed, loop, explore)
        loop.elapsed = time.perf_counter() - started
        row.update(total_steps=loop.total_steps, wall_time=loop.elapsed)
        rows.append(row)
        recent.append(row["success"])
        loop.episode += 1
        bar.update(1)
        bar.set_postfix(sr100=f"{np.mean(recent):.2f}", tau=f"{row['temperature']:.3f}",
                        sps=f"{loop.total_steps / max(loop.elapsed, 1e-9):.0f}")  # fmt: skip
        if loop.episode % train_config.checkpoint_every == 0 and loop.episode < train_config.episodes:
            _save_checkpoint(checkpoint, run_config, learner, explore, loop, rows)
            log.info("episode %d: recent SR %.2f, tau %.3f, %.0f steps/s", loop.episode, np.mean(recent),
                     row["temperature"], loop.total_steps / max(loop.elapsed, 1e-9))  # fmt: skip
    bar.close()
    model_path = _write_outputs(out_dir, run_config, learner, rows)
    checkpoint.unlink(missing_ok=True)
    log.info("wrote %s after %.1f s", model_path, loop.elapsed)
    return model_path


def _run_episode(
    env: GridNavEnv,
    learner: Learner,
    config: TrainConfig,
    seed: int,
    loop: _Progress,
    explore: np.random.Generator,
) -> dict[str, Any]:
    """One training episode on environment seed ``config.env_seed(seed, episode)``; returns its log row."""
    env_seed = config.env_seed(seed, loop.episode)
    env.reset(seed=env_seed)
    state = learner.observe(env.state_index)
    first_temperature = config.temperature(loop.episode, loop.total_steps + 1)
    episode_return, losses = 0.0, []
    while True:
        # Act: Boltzmann over the Q-values at the run's current temperature (ε: a random valid action).
        loop.total_steps += 1
        temperature = config.temperature(loop.episode, loop.total_steps)
        action = boltzmann_action(
            learner.q_values(state), temperature, config.epsilon, env.valid_actions_list(), explore,
            config.explore_valid_only,
        )
        # Step the environment and observe the next state (its one spike train, if stored).
        reward, terminated, truncated = env.step_fast(action)
        next_state = learner.observe(env.state_index)
        # Store and learn; the learner syncs its target network on its own step count.
        done = terminated or (truncated and not config.bootstrap_on_timeout)
        loss = learner.learn(state, action, reward, next_state, done)
        if loss is not None:
            losses.append(loss)
        episode_return += reward
        state = next_state
        if terminated or truncated:
            break
    return {
        "episode": loop.episode,
        "env_seed": env_seed,
        "return": episode_return,
        "steps": env.steps,
        "outcome": env.outcome,
        "success": env.outcome == "goal",
        "temperature": first_temperature,
        "mean_loss": float(np.mean(losses)) if losses else math.nan,
    }


def _save_checkpoint(
    path: Path,
    run_config: dict[str, Any],
    learner: Learner,
    explore: np.random.Generator,
    loop: _Progress,
    rows: list[dict[str, Any]],
) -> None:
    """Everything the loop needs to continue exactly: learner, generators, counters, log rows."""
    payload = {
        "run_config": run_config,
        "learner": learner.state_dict(),
        "explore": explore.bit_generator.state,
        "loop": asdict(loop),
        "rows": rows,
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def _resume(
    path: Path, run_config: dict[str, Any], learner: Learner, explore: np.random.Generator
) -> tuple[_Progress, list[dict[str, Any]]]:
    """Restore a checkpoint written by the same run configuration."""
    try:
        payload = torch.load(path, weights_only=False)
    except Exception as exc:  # a truncated or foreign file: say which and how to recover
        raise ArtefactError(f"checkpoint {path} is unreadable ({exc}); delete it to restart the run") from exc
    if payload["run_config"] != run_config:
        raise ArtefactError(
            f"checkpoint {path} belongs to another configuration; delete it to start this run afresh"
        )
    learner.load_state_dict(payload["learner"])
    explore.bit_generator.state = payload["explore"]
    return _Progress(**payload["loop"]), payload["rows"]


def _write_outputs(out_dir: Path, run_config: dict[str, Any], learner: Learner, rows: list[dict[str, Any]]) -> Path:
    """model.pt (weights + config), train_log.parquet (one row per episode), meta.json (provenance)."""
    meta = provenance(run_config, seed=run_config["seed"])
    frame = pd.DataFrame(rows, columns=list(LOG_COLUMNS))
    frame["success"] = frame["success"].astype(bool)
    write_parquet(out_dir / "train_log.parquet", frame, meta)
    model_path = out_dir / "model.pt"
    with atomic_path(model_path) as tmp:
        torch.save({**run_config, **learner.model_payload(), "provenance": meta}, tmp)
    summary = {
        "episodes": len(frame),
        "total_steps": int(frame["total_steps"].iloc[-1]) if len(frame) else 0,
        "wall_time_s": float(frame["wall_time"].iloc[-1]) if len(frame) else 0.0,
        "train_success_rate_last100": float(frame["success"].tail(100).mean()) if len(frame) else math.nan,
    }
    write_json(out_dir / "meta.json", {**meta, "summary": summary})
    return model_path
