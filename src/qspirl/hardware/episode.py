"""The hardware episode (paper §IV-D): one test episode with the circuit run on the backend at every step.

The classical layers run on the CPU; at every step the circuit runs on the backend (1024 shots by
default) and the action is the argmax of the Q-values computed from the measured ⟨Z_i⟩, online.
Beside it every step records the exact branch (the Q-table's row), so the two can be compared.
Every step is logged (both actions, |Δ⟨Z⟩|) as it is taken, with an optional progress bar.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from ..agents.networks import QSNN, QNetwork
from ..constants import protocol_of
from ..env.grid import EnvConfig, GridNavEnv
from ..evaluation.evaluate import masked_argmax, run_episode
from .config import HardwareConfig
from .exact import head_q
from .runner import CircuitRunner, circuit_runner, set_up

log = logging.getLogger(__name__)

#: Columns of ``results/hardware/episode.parquet``, one row per step.
STEP_COLUMNS: tuple[str, ...] = (
    "step",
    "state_index",
    "rates",
    "z_backend",
    "z_exact",
    "q_backend",
    "q_exact",
    "action_backend",
    "action_exact",
    "agree",
    "job_id",
    "shots",
    "seconds",
)


@dataclass
class HardwarePolicy:
    """The greedy online policy on backend ⟨Z⟩; records (and logs) every step beside the exact branch."""

    network: QSNN
    rates: np.ndarray
    z_exact: np.ndarray
    q_exact: np.ndarray
    runner: CircuitRunner
    mask_invalid: bool = False
    rows: list[dict[str, Any]] = field(default_factory=list)
    bar: tqdm | None = None  # advanced by one at every step

    def __call__(self, state_index: int, valid: list[bool]) -> int:
        """Run the circuit for this state's rates; return the greedy action of the resulting Q-values
        (over the valid actions when ``mask_invalid``, as the evaluation protocol)."""
        step = len(self.rows)
        start = time.perf_counter()
        z_backend, job_id, shots = self.runner.expval(self.rates[state_index], step)
        q_backend = head_q(self.network, z_backend)
        mask = valid if self.mask_invalid else [True] * len(valid)
        action, exact = masked_argmax(q_backend.tolist(), mask), masked_argmax(self.q_exact[state_index].tolist(), mask)
        self.rows.append(
            {
                "step": step,
                "state_index": int(state_index),
                "rates": self.rates[state_index].tolist(),
                "z_backend": z_backend.tolist(),
                "z_exact": self.z_exact[state_index].tolist(),
                "q_backend": q_backend.tolist(),
                "q_exact": self.q_exact[state_index].tolist(),
                "action_backend": action,
                "action_exact": exact,
                "agree": action == exact,
                "job_id": job_id,
                "shots": shots,
                "seconds": time.perf_counter() - start,
            }
        )
        self._report(self.rows[-1])
        return action

    def _report(self, row: Mapping[str, Any]) -> None:
        """Log one recorded step, and advance the progress bar."""
        z_error = float(np.abs(np.subtract(row["z_backend"], row["z_exact"])).mean())
        agree = "agree" if row["agree"] else "differ"
        log.info(
            "step %d: state %d, action %d on the backend, %d on the exact branch (%s), mean |Δ⟨Z⟩| %.4f, %.2f s",
            row["step"],
            row["state_index"],
            row["action_backend"],
            row["action_exact"],
            agree,
            z_error,
            row["seconds"],
        )
        if self.bar is not None:
            agreed = sum(step["agree"] for step in self.rows)
            self.bar.update(1)
            self.bar.set_postfix(agree=f"{agreed}/{len(self.rows)}", dz=f"{z_error:.3f}")

    def frame(self) -> pd.DataFrame:
        """The recorded steps, one row each, columns :data:`STEP_COLUMNS`."""
        return pd.DataFrame(self.rows, columns=list(STEP_COLUMNS))


@dataclass(frozen=True)
class HardwareRun:
    """What a hardware run produced: the episode row, the per-step frame, the metrics."""

    episode: dict[str, Any]
    steps: pd.DataFrame
    metrics: dict[str, Any]


def episode_env(env_config: EnvConfig, config: HardwareConfig) -> EnvConfig:
    """The test environment of the episode, with its step limit capped by ``hardware.max_steps``."""
    if config.max_steps is None:
        return env_config
    return env_config.with_(max_steps=min(env_config.max_steps, config.max_steps))


def run_hardware_episode(
    network: QNetwork,
    table: np.ndarray,
    env_config: EnvConfig,
    config: HardwareConfig,
    encoding_seed: int,
    threads: int = 1,
    mask_invalid: bool = False,
    progress: bool = False,
) -> HardwareRun:
    """Play test episode ``config.seed`` with the VQC on the backend; the exact branch beside it.

    The episode plays one greedy protocol, the headline one (``mask_invalid``): on an IBM device a
    second episode would pay for a second set of jobs.

    Each step is logged as it is taken, each job's id as it is submitted; ``progress`` shows a bar.
    """
    started = time.perf_counter()
    setup = set_up(network, table, config, encoding_seed)
    test_env = episode_env(env_config, config)
    env, limit = GridNavEnv(test_env, training=False), test_env.max_steps
    log.info(
        "hardware episode: test seed %d on %s, %d shots per circuit, at most %d steps",
        config.seed,
        config.backend,
        config.shots,
        limit,
    )
    bar = tqdm(total=limit, disable=not progress, desc=f"hardware {config.backend}", unit="step")
    with circuit_runner(setup.network, setup.backend, config, threads) as (runner, circuit), bar:
        policy = HardwarePolicy(setup.network, setup.rates, setup.z_exact, setup.q_exact, runner, mask_invalid, bar=bar)
        setup_seconds = time.perf_counter() - started
        episode = run_episode(policy, env, config.seed)
    steps = policy.frame()
    log.info(
        "episode over: %s after %d steps, %d of them with the exact branch's action",
        episode["outcome"],
        len(steps),
        int(steps["agree"].sum()),
    )
    metrics = episode_metrics(episode, steps, config, setup.backend.name) | circuit
    seconds = steps["seconds"]
    metrics["encoding_seed"] = encoding_seed
    metrics["protocol"] = protocol_of(mask_invalid)
    metrics["seconds"] = {"setup": setup_seconds, "episode": float(seconds.sum()), "per_step": float(seconds.mean())}
    return HardwareRun(episode, steps, metrics)


def episode_metrics(
    episode: Mapping[str, Any], steps: pd.DataFrame, config: HardwareConfig, backend_name: str
) -> dict[str, Any]:
    """SR, SPL, PL, TR of the episode, how it ran, and how often the backend agreed with the exact branch."""
    z_error = np.abs(np.stack(steps["z_backend"]) - np.stack(steps["z_exact"]))
    return {
        "skipped": False,
        "backend": config.backend,
        "backend_name": backend_name,
        "shots": config.shots,
        "seed": config.seed,
        "outcome": episode["outcome"],
        "steps": int(episode["steps"]),
        "sr": float(bool(episode["success"])),
        "spl": float(episode["spl"]),
        "pl": float(episode["path_length"]),
        "tr": float(episode["turn_rate"]),
        "shortest_path_length": float(episode["shortest_path_length"]),
        "action_agreement": float(steps["agree"].mean()),
        "n_disagreements": int((~steps["agree"]).sum()),
        "mean_abs_z_error": float(z_error.mean()),
        "job_ids": steps["job_id"].tolist(),
        "hardware": config.to_dict(),
    }


def skipped_run(config: HardwareConfig) -> HardwareRun:
    """The outputs of a run that ``hardware.backend: none`` skips: they say so."""
    reason = "hardware.backend is none; set it to fake_fez (local) or an IBM backend name to run"
    metrics = {"skipped": True, "reason": reason, "backend": config.backend, "hardware": config.to_dict()}
    return HardwareRun({}, pd.DataFrame(columns=list(STEP_COLUMNS)), metrics)
