"""Training: one loop for the four DQN agents and the tabular TD(0) agent, with the same exploration,
run for a bundle of K runs in lockstep (a single run is a bundle of one).

Read top to bottom like CleanRL's ``dqn.py``: every hyperparameter lives in :class:`TrainConfig`
(:mod:`qspirl.training.config`), every random stream of a run (exploration, replay sampling,
Poisson spikes) is spawned from one ``numpy.random.SeedSequence`` of its seed (:func:`run_streams`),
and one environment step of the bundle is one block of :func:`_step` (act, step the environments,
store, learn, sync the targets; :class:`~qspirl.training.dqn.DQNLearner`,
:class:`~qspirl.training.tabular.TabularLearner`). Every run of the bundle takes one step per
block, so the K networks act in one forward pass and learn in one backward pass
(:mod:`qspirl.agents.stacked`); a run that has played its last episode writes its artefacts and
leaves the bundle. A run consumes its own streams in the order it would alone, and its numbers do
not depend on the others (tests/unit/training/test_bundle.py), so its artefacts are the same in any
bundle. The whole bundle is checkpointed (environments mid-episode included) so that a killed
bundle resumes to the same models, bit for bit.

The defaults follow the paper (§III-C) and, where it is silent, the authors' public training code:
Boltzmann exploration over the valid actions with a temperature decayed per environment step
(:mod:`qspirl.agents.exploration`), episode k of every run on environment seed k, the tabular TD step size
equal to the paper's learning rate, and spiking agents that encode each visited state once and
replay that spike train (:mod:`qspirl.agents.replay`). Each of these has a switch (docs/choices.md
lists them).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from .. import allocator
from ..agents.exploration import boltzmann_action
from ..agents.hparams import build_params
from ..agents.replay import Observation
from ..artefacts import atomic_path, provenance, write_json, write_parquet
from ..constants import AGENTS
from ..env.grid import EnvConfig, GridNavEnv
from ..errors import ArtefactError, ConfigError
from .bundles import RunSpec, check_bundle
from .config import DEVICES, TrainConfig, run_streams
from .dqn import DQNLearner, Transition
from .tabular import TabularLearner

log = logging.getLogger(__name__)

CHECKPOINT_NAME = "checkpoint.pt"
#: Columns of ``train_log.parquet``, one row per episode (``temperature``: at its first step).
LOG_COLUMNS = (
    "episode",
    "env_seed",
    "return",
    "steps",
    "outcome",
    "success",
    "temperature",
    "mean_loss",
    "total_steps",
    "wall_time",
)


class Learner(Protocol):
    """What differs between the tabular and the network agents, for the runs still in the bundle
    (positions 0 … K−1): observing, acting values, storing, learning, leaving."""

    def __len__(self) -> int:
        """The number of runs still in the bundle."""

    def observe(self, positions: Sequence[int], state_indices: Sequence[int]) -> list[Observation]:
        """The observations of the runs at ``positions`` (with one spike train each, if stored)."""

    def q_values(self, observations: Sequence[Observation]) -> np.ndarray:
        """Q-values (K, 5) of every run's current state, for acting."""

    def store(self, transitions: Sequence[Transition]) -> None:
        """Keep each run's transition for learning (the replay buffers; a table: the latest one)."""

    def update(self) -> list[float] | None:
        """Learn when due; the losses of any gradient steps taken (one per run)."""

    def sync(self) -> None:
        """Copy the online networks into the targets when due (a table has no target)."""

    def keep(self, positions: Sequence[int]) -> None:
        """Keep only the runs at ``positions`` (the others have finished)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume learning exactly."""

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict`."""

    def model_payload(self, position: int) -> dict[str, Any]:
        """What ``model.pt`` of the run at ``position`` stores besides its configuration."""


def make_learner(
    agent: str,
    hparams: Sequence[Mapping[str, Any]],
    config: TrainConfig,
    seeds: Sequence[int],
    device: torch.device | str = "cpu",
) -> Learner:
    """The learner of a bundle of ``agent`` runs; an unknown name is a ConfigError listing the known ones."""
    if agent not in AGENTS:
        raise ConfigError(f"agent '{agent}' is unknown; choose one of {', '.join(AGENTS)}")
    if agent == "qtable":
        if any(hparams):
            raise ConfigError(f"the qtable agent takes no hyperparameters; got {sorted(next(h for h in hparams if h))}")
        return TabularLearner(config, len(seeds))
    return DQNLearner(agent, hparams, config, seeds, device)


def resolve_device(name: str) -> torch.device:
    """The torch device of ``train.device``: ``cpu``, ``cuda`` (refused without one) or ``auto``."""
    available = torch.cuda.is_available()
    if name == "cuda" and not available:
        raise ConfigError("train.device is cuda but torch sees no CUDA device here; set train.device: cpu or auto")
    if name not in DEVICES:
        raise ConfigError(f"train.device={name!r} is unknown; choose one of {', '.join(DEVICES)}")
    return torch.device("cuda" if name == "cuda" or (name == "auto" and available) else "cpu")


@dataclass
class _Run:
    """One run of a bundle: its configuration, environment, exploration stream, counters, log, the
    episode in progress and, once finished, its model payload."""

    spec: RunSpec
    config: dict[str, Any]
    env: GridNavEnv
    explore: np.random.Generator
    episode: int = 0
    total_steps: int = 0
    rows: list[dict[str, Any]] = field(default_factory=list)
    state: Observation | None = None
    env_seed: int = 0
    first_temperature: float = 0.0
    episode_return: float = 0.0
    losses: list[float] = field(default_factory=list)
    payload: dict[str, Any] | None = None


def run_config(spec: RunSpec, env_config: EnvConfig, train_config: TrainConfig) -> dict[str, Any]:
    """What identifies a run (recorded in its model and checked on resume): agent, every
    hyperparameter resolved, environment, training configuration, seed."""
    return {
        "agent": spec.agent,
        "hparams": build_params(spec.agent, spec.hparams).to_dict(),
        "env": env_config.to_dict(),
        "train": asdict(train_config),
        "seed": spec.seed,
    }


def train(
    agent: str,
    hparams: Mapping[str, Any] | None,
    env_config: EnvConfig,
    train_config: TrainConfig,
    seed: int,
    out_dir: str | Path,
    progress: bool = False,
) -> Path:
    """Train one agent (a bundle of one) and write ``model.pt``, ``train_log.parquet`` and
    ``meta.json`` into ``out_dir``; the path of ``model.pt``. See :func:`train_bundle`."""
    return train_bundle([RunSpec(agent, hparams or {}, seed, Path(out_dir))], env_config, train_config, progress)[0]


def train_bundle(
    runs: Sequence[RunSpec],
    env_config: EnvConfig,
    train_config: TrainConfig,
    progress: bool = False,
) -> list[Path]:
    """Train the runs of one bundle (:mod:`qspirl.training.bundles`) in lockstep, each into its
    ``out_dir``; the paths of their ``model.pt``, in order.

    The bundle's checkpoint is ``checkpoint.pt`` in its first run's directory: if it exists from an
    interrupted bundle of the same runs, training resumes from it. Each run records every
    hyperparameter, defaults resolved, so a model or checkpoint keeps its meaning when a later
    version changes a default (a checkpoint of another default is refused).
    """
    check_bundle(runs)
    allocator.keep_freed_memory()
    for spec in runs:
        train_config.check_seeds(spec.seed)
        Path(spec.out_dir).mkdir(parents=True, exist_ok=True)
    device = resolve_device(train_config.device)
    bundle = [
        _Run(spec, run_config(spec, env_config, train_config), GridNavEnv(env_config, training=True),
             np.random.default_rng(run_streams(spec.seed)["explore"]))
        for spec in runs
    ]  # fmt: skip
    configs = [run.config["hparams"] for run in bundle]
    seeds = [spec.seed for spec in runs]
    learner = make_learner(runs[0].agent, configs, train_config, seeds, device)
    checkpoint = Path(runs[0].out_dir) / CHECKPOINT_NAME
    elapsed = 0.0
    if checkpoint.exists():
        bundle, elapsed = _resume(checkpoint, bundle, learner)
        log.info("resumed %s at episodes %s", checkpoint, [run.episode for run in bundle])
    meta = {"device": str(device), "bundle": [str(spec.out_dir) for spec in runs]}
    size, episodes = env_config.size, train_config.episodes
    log.info("training %d %s run(s) on %d×%d, seeds %s, %d episodes each, on %s", len(runs), runs[0].agent, size, size,
             seeds, episodes, device)  # fmt: skip
    for run in bundle:
        if run.payload is not None:
            _write_outputs(run, meta)
    active = [i for i, run in enumerate(bundle) if run.payload is None]
    done = sum(run.episode for run in bundle)
    bar = tqdm(
        total=train_config.episodes * len(bundle), initial=done, disable=not progress, desc=runs[0].agent, unit="ep"
    )
    started = time.perf_counter() - elapsed
    every = train_config.checkpoint_every
    next_checkpoint = (min((bundle[i].episode for i in active), default=0) // every + 1) * every
    while active:
        members = [bundle[i] for i in active]
        finished = _step(members, learner, train_config, time.perf_counter() - started, bar)
        for position in finished:
            members[position].payload = learner.model_payload(position)
            _write_outputs(members[position], meta)
        if finished:
            staying = [p for p in range(len(members)) if p not in finished]
            if staying:
                learner.keep(staying)
            active = [active[p] for p in staying]
        slowest = min((bundle[i].episode for i in active), default=train_config.episodes)
        if slowest >= next_checkpoint and active:
            next_checkpoint = (slowest // every + 1) * every
            _save_checkpoint(checkpoint, bundle, learner, active, time.perf_counter() - started)
            log.info("checkpoint at episodes %s, %.0f steps/s", [r.episode for r in bundle], _rate(bundle, started))
    bar.close()
    checkpoint.unlink(missing_ok=True)
    log.info("wrote %d run(s) after %.1f s", len(bundle), time.perf_counter() - started)
    return [Path(spec.out_dir) / "model.pt" for spec in runs]


def _rate(bundle: Sequence[_Run], started: float) -> float:
    """Environment steps per second summed over the bundle's runs."""
    return sum(run.total_steps for run in bundle) / max(time.perf_counter() - started, 1e-9)


def _begin_episode(run: _Run, config: TrainConfig) -> None:
    """Reset the run's environment to its next training episode's seed (``config.env_seed``)."""
    run.env_seed = config.env_seed(run.spec.seed, run.episode)
    run.env.reset(seed=run.env_seed)
    run.first_temperature = config.temperature(run.episode, run.total_steps + 1)
    run.episode_return, run.losses = 0.0, []


def _step(members: Sequence[_Run], learner: Learner, config: TrainConfig, elapsed: float, bar: tqdm) -> list[int]:
    """One environment step of every run in the bundle; the positions of the runs that finished."""
    starting = [p for p, run in enumerate(members) if run.state is None]
    for p in starting:
        _begin_episode(members[p], config)
    for p, observation in zip(
        starting, learner.observe(starting, [members[p].env.state_index for p in starting]), strict=True
    ):
        members[p].state = observation
    # Act: Boltzmann over each run's Q-values at its current temperature (ε: a random valid action).
    q_values = learner.q_values([run.state for run in members])
    actions = []
    for run, q in zip(members, q_values, strict=True):
        run.total_steps += 1
        temperature = config.temperature(run.episode, run.total_steps)
        valid = run.env.valid_actions_list()
        actions.append(boltzmann_action(q, temperature, config.epsilon, valid, run.explore, config.explore_valid_only))
    # Step the environments and observe the next states (one spike train each, if stored).
    outcomes = [run.env.step_fast(action) for run, action in zip(members, actions, strict=True)]
    positions = range(len(members))
    next_states = learner.observe(positions, [run.env.state_index for run in members])
    # Store the transitions; a timeout counts as done unless bootstrap_on_timeout.
    learner.store([
        (run.state, action, reward, nxt, terminated or (truncated and not config.bootstrap_on_timeout))
        for run, action, (reward, terminated, truncated), nxt in zip(members, actions, outcomes, next_states,
                                                                      strict=True)
    ])  # fmt: skip
    # Learn: DQN past learning_starts, one gradient step per run on its replayed batch; a table, one TD(0) step.
    losses = learner.update()
    # Sync the target networks every target_sync stored transitions (a table has none).
    learner.sync()
    finished = []
    for p, run, (reward, terminated, truncated), nxt in zip(positions, members, outcomes, next_states, strict=True):
        run.episode_return += reward
        if losses is not None:
            run.losses.append(losses[p])
        run.state = nxt
        if terminated or truncated:
            run.rows.append(_episode_row(run, elapsed))
            run.episode += 1
            run.state = None
            bar.update(1)
            if run.episode == config.episodes:
                finished.append(p)
    return finished


def _episode_row(run: _Run, elapsed: float) -> dict[str, Any]:
    """The log row of the run's episode that just ended."""
    return {
        "episode": run.episode,
        "env_seed": run.env_seed,
        "return": run.episode_return,
        "steps": run.env.steps,
        "outcome": run.env.outcome,
        "success": run.env.outcome == "goal",
        "temperature": run.first_temperature,
        "mean_loss": float(np.mean(run.losses)) if run.losses else math.nan,
        "total_steps": run.total_steps,
        "wall_time": elapsed,
    }


def _save_checkpoint(
    path: Path, bundle: Sequence[_Run], learner: Learner, active: Sequence[int], elapsed: float
) -> None:
    """Everything the bundle needs to continue exactly: runs (environments, generators, counters,
    logs, episodes in progress, finished models), the learner of the active runs, elapsed time."""
    payload = {
        "run_configs": [run.config for run in bundle],
        "runs": list(bundle),
        "active": list(active),
        "learner": learner.state_dict(),
        "elapsed": elapsed,
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def _resume(path: Path, bundle: list[_Run], learner: Learner) -> tuple[list[_Run], float]:
    """Restore a checkpoint written by a bundle of the same runs."""
    try:
        payload = torch.load(path, weights_only=False)
        configs = payload["run_configs"]
    except Exception as exc:  # a truncated or foreign file: say which and how to recover
        raise ArtefactError(f"checkpoint {path} is unreadable ({exc}); delete it to restart the run") from exc
    if configs != [run.config for run in bundle]:
        raise ArtefactError(
            f"checkpoint {path} belongs to another configuration or bundle; delete it to start these runs afresh"
        )
    restored = payload["runs"]
    for run, old in zip(restored, bundle, strict=True):
        run.spec = old.spec  # the same run, perhaps in a moved results directory
    learner.keep(payload["active"])
    learner.load_state_dict(payload["learner"])
    return restored, payload["elapsed"]


def _write_outputs(run: _Run, bundle_meta: Mapping[str, Any]) -> Path:
    """model.pt (weights + config), train_log.parquet (one row per episode), meta.json (provenance)."""
    out_dir = Path(run.spec.out_dir)
    meta = {**provenance(run.config, seed=run.config["seed"]), "training": dict(bundle_meta)}
    frame = pd.DataFrame(run.rows, columns=list(LOG_COLUMNS))
    frame["success"] = frame["success"].astype(bool)
    write_parquet(out_dir / "train_log.parquet", frame, meta)
    model_path = out_dir / "model.pt"
    with atomic_path(model_path) as tmp:
        torch.save({**run.config, **run.payload, "provenance": meta}, tmp)
    summary = {
        "episodes": len(frame),
        "total_steps": int(frame["total_steps"].iloc[-1]) if len(frame) else 0,
        "wall_time_s": float(frame["wall_time"].iloc[-1]) if len(frame) else 0.0,
        "train_success_rate_last100": float(frame["success"].tail(100).mean()) if len(frame) else math.nan,
    }
    write_json(out_dir / "meta.json", {**meta, "summary": summary})
    return model_path
