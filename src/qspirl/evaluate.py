"""Greedy evaluation (SPEC §6): one episode per seed, actions from a policy over state indices."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import pandas as pd

from . import metrics
from .env import FORWARD_ACTION, EnvConfig, GridNavEnv
from .qtable import greedy_policy

#: Columns of a per-episode evaluation frame, in order.
EPISODE_COLUMNS = (
    "seed", "outcome", "success", "steps", "path_length", "shortest_path_length", "spl", "turn_rate",
    "actions", "agent_path", "dynamic_paths", "static_obstacles",
)  # fmt: skip

Policy = Callable[[int], int]


def run_episode(policy: Policy, env: GridNavEnv, seed: int) -> dict[str, Any]:
    """Play one episode of ``env`` on layout ``seed`` with ``policy``; return its row of metrics."""
    env.reset(seed=seed)
    cfg = env.config
    agent_path = [list(env.agent_pos)]
    dynamic_paths = [[list(p)] for p in env.dynamic_positions]
    actions: list[int] = []
    while env.outcome is None:
        action = int(policy(env.state_index))
        env.step_fast(action)
        actions.append(action)
        agent_path.append(list(env.agent_pos))
        for trace, position in zip(dynamic_paths, env.dynamic_positions, strict=True):
            trace.append(list(position))
    success = env.outcome == "goal"
    length = metrics.path_length(agent_path)
    shortest = metrics.shortest_path_or_nan(cfg.size, env.static_obstacles, cfg.start, cfg.goal)
    return {
        "seed": seed,
        "outcome": env.outcome,
        "success": success,
        "steps": env.steps,
        "path_length": length,
        "shortest_path_length": shortest,
        "spl": metrics.episode_spl(success, length, shortest),
        "turn_rate": metrics.turn_rate(actions, forward_action=FORWARD_ACTION),
        "actions": actions,
        "agent_path": agent_path,
        "dynamic_paths": dynamic_paths,
        "static_obstacles": [list(c) for c in env.static_obstacles],
    }


def table_policy(table: np.ndarray) -> Policy:
    """The deterministic greedy policy of a Q-table."""
    actions = greedy_policy(table).tolist()
    return actions.__getitem__


def evaluate_policy(table: np.ndarray, env_config: EnvConfig, seeds: Iterable[int]) -> pd.DataFrame:
    """One greedy episode per seed, without the training-only obstacle; one row per episode."""
    return evaluate_with(table_policy(table), env_config, seeds)


def evaluate_with(policy: Policy, env_config: EnvConfig, seeds: Iterable[int]) -> pd.DataFrame:
    """:func:`evaluate_policy` for any policy over state indices (e.g. one that runs a circuit)."""
    env = GridNavEnv(env_config, training=False)
    rows = [run_episode(policy, env, seed) for seed in seeds]
    return pd.DataFrame(rows, columns=list(EPISODE_COLUMNS))
