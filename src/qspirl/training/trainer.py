"""Training: one loop for the four DQN agents and the tabular TD(0) agent, with the same exploration.

Read top to bottom like CleanRL's ``dqn.py``: every hyperparameter lives in :class:`TrainConfig`
(:mod:`qspirl.training.config`), every random stream (exploration, replay sampling, Poisson spikes) is
spawned from one ``numpy.random.SeedSequence`` of the run seed (:func:`run_streams`), one
environment step is one block of :func:`_run_episode` (act, step the environment, store, learn,
sync the target; :class:`~qspirl.training.dqn.DQNLearner`,
:class:`~qspirl.training.tabular.TabularLearner`), and the whole
loop state is checkpointed at episode boundaries so that a killed run resumes to the same model,
bit for bit.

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
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from ..agents.exploration import boltzmann_action
from ..agents.hparams import build_params
from ..agents.replay import Observation
from ..artefacts import atomic_path, provenance, write_json, write_parquet
from ..constants import AGENTS
from ..env.grid import EnvConfig, GridNavEnv
from ..errors import ArtefactError, ConfigError
from .bundles import RunSpec, check_bundle
from .config import TrainConfig, run_streams
from .dqn import DQNLearner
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
    """What differs between the tabular and the network agents: observing, acting values, storing and learning."""

    def observe(self, state_index: int) -> Observation:
        """The observation of a visited state (with its one spike train, if the agent stores it)."""

    def q_values(self, state: Observation) -> np.ndarray:
        """Q-values of one state, for acting."""

    def store(self, state: Observation, action: int, reward: float, next_state: Observation, done: bool) -> None:
        """Keep one transition for learning (the replay buffer; the table: the latest transition)."""

    def update(self) -> float | None:
        """Learn when due; return the loss of any gradient step taken."""

    def sync(self) -> None:
        """Copy the online network into the target when due (the table has no target)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume learning exactly."""

    def load_state_dict(self, data: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict`."""

    def model_payload(self) -> dict[str, Any]:
        """What ``model.pt`` stores besides the run configuration."""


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

    The run records every hyperparameter, defaults resolved, so a model or checkpoint keeps its
    meaning when a later version changes a default (a checkpoint of another default is refused).
    """
    hparams = build_params(agent, hparams).to_dict()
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
    log.info(
        "training %s %s on %d×%d, seed %d, %d episodes",
        agent,
        hparams,
        env_config.size,
        env_config.size,
        seed,
        train_config.episodes,
    )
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
        bar.set_postfix(
            sr100=f"{np.mean(recent):.2f}",
            tau=f"{row['temperature']:.3f}",
            sps=f"{loop.total_steps / max(loop.elapsed, 1e-9):.0f}",
        )
        if loop.episode % train_config.checkpoint_every == 0 and loop.episode < train_config.episodes:
            _save_checkpoint(checkpoint, run_config, learner, explore, loop, rows)
            log.info(
                "episode %d: recent SR %.2f, tau %.3f, %.0f steps/s",
                loop.episode,
                np.mean(recent),
                row["temperature"],
                loop.total_steps / max(loop.elapsed, 1e-9),
            )
    bar.close()
    model_path = _write_outputs(out_dir, run_config, learner, rows)
    checkpoint.unlink(missing_ok=True)
    log.info("wrote %s after %.1f s", model_path, loop.elapsed)
    return model_path


def train_bundle(
    runs: Sequence[RunSpec],
    env_config: EnvConfig,
    train_config: TrainConfig,
    progress: bool = False,
) -> list[Path]:
    """Train the runs of one bundle (:mod:`qspirl.training.bundles`), each into its ``out_dir``; the
    paths of their ``model.pt``, in order. The bundle's checkpoint lives in its first run's directory."""
    check_bundle(runs)
    return [train(run.agent, run.hparams, env_config, train_config, run.seed, run.out_dir, progress) for run in runs]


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
            learner.q_values(state),
            temperature,
            config.epsilon,
            env.valid_actions_list(),
            explore,
            config.explore_valid_only,
        )
        # Step the environment and observe the next state (its one spike train, if stored).
        reward, terminated, truncated = env.step_fast(action)
        next_state = learner.observe(env.state_index)
        # Store the transition; a timeout counts as done unless bootstrap_on_timeout.
        done = terminated or (truncated and not config.bootstrap_on_timeout)
        learner.store(state, action, reward, next_state, done)
        # Learn: DQN past learning_starts, one gradient step on a replayed batch; the table, one TD(0) step.
        loss = learner.update()
        if loss is not None:
            losses.append(loss)
        # Sync the target network every target_sync stored transitions (the table has none).
        learner.sync()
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
        raise ArtefactError(f"checkpoint {path} belongs to another configuration; delete it to start this run afresh")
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
