"""Greedy evaluation (paper §III-E, §III-F): one episode per seed, actions from a policy over states.

A policy sees the state index and the mask of valid actions (the next cell inside the grid). Two
greedy protocols of a Q-table: ``unmasked``, the argmax over all five actions, the paper's
π(s) = argmax_a Q(s, a) (§III-D) and what the authors' evaluation routine computes; ``masked``, the
argmax over the valid actions only (``evaluate.mask_invalid: true``). With valid-only exploration an
action never taken in training keeps its initial Q, so the unmasked argmax walks out of the grid
wherever the tried actions look worse. Both are cheap, so every evaluation plays both: a frame
holds one row per protocol and seed, told apart by its ``protocol`` column, and
:func:`qspirl.evaluation.metrics.of_protocol` takes one protocol's rows. Path lengths are in metres
(``cell_size_m`` per axis-aligned move, as the paper's PL (m) column).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..constants import FORWARD_ACTION, PROTOCOLS
from ..env.grid import EnvConfig, GridNavEnv
from ..training.qtable import greedy_policy
from . import metrics
from .metrics import check_protocol

#: Columns of a per-episode evaluation frame, in order.
EPISODE_COLUMNS = (
    "protocol",
    "seed",
    "outcome",
    "success",
    "steps",
    "path_length",
    "shortest_path_length",
    "spl",
    "turn_rate",
    "actions",
    "agent_path",
    "dynamic_paths",
    "static_obstacles",
)

#: A policy: (state index, valid-action mask) → action.
Policy = Callable[[int, list[bool]], int]


def run_episode(policy: Policy, env: GridNavEnv, seed: int) -> dict[str, Any]:
    """Play one episode of ``env`` on layout ``seed`` with ``policy``; return its row of metrics.

    ``path_length`` and ``shortest_path_length`` are in metres (grid lengths × ``cell_size_m``).
    """
    env.reset(seed=seed)
    cfg = env.config
    agent_path = [list(env.agent_pos)]
    dynamic_paths = [[list(p)] for p in env.dynamic_positions]
    actions: list[int] = []
    while env.outcome is None:
        action = int(policy(env.state_index, env.valid_actions_list()))
        env.step_fast(action)
        actions.append(action)
        agent_path.append(list(env.agent_pos))
        for trace, position in zip(dynamic_paths, env.dynamic_positions, strict=True):
            trace.append(list(position))
    success = env.outcome == "goal"
    length = metrics.path_length(agent_path) * cfg.cell_size_m
    shortest = metrics.shortest_path_or_nan(cfg.size, env.static_obstacles, cfg.start, cfg.goal) * cfg.cell_size_m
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


def masked_argmax(q_values: Sequence[float], valid: Sequence[bool]) -> int:
    """The first action of highest Q among the valid ones (all actions when none is valid)."""
    choices = [a for a, ok in enumerate(valid) if ok] or list(range(len(q_values)))
    return max(choices, key=lambda a: (q_values[a], -a))


def table_policy(table: np.ndarray, mask_invalid: bool = False) -> Policy:
    """The deterministic greedy policy of a Q-table, over the valid actions or over all five."""
    if not mask_invalid:
        actions = greedy_policy(table).tolist()
        return lambda state, valid: actions[state]
    rows = table.tolist()
    return lambda state, valid: masked_argmax(rows[state], valid)


def evaluate_policy(
    table: np.ndarray, env_config: EnvConfig, seeds: Iterable[int], protocols: Sequence[str] = PROTOCOLS
) -> pd.DataFrame:
    """One greedy episode per protocol and seed, without the training-only obstacle; one row each."""
    seeds = list(seeds)
    frames = []
    for protocol in protocols:
        check_protocol(protocol)
        frames.append(evaluate_with(table_policy(table, protocol == "masked"), env_config, seeds, protocol))
    return pd.concat(frames, ignore_index=True)


def evaluate_with(
    policy: Policy, env_config: EnvConfig, seeds: Iterable[int], protocol: str = "unmasked"
) -> pd.DataFrame:
    """The episodes of any policy over state indices (e.g. one that runs a circuit), labelled ``protocol``."""
    env = GridNavEnv(env_config, training=False)
    rows = [{"protocol": protocol, **run_episode(policy, env, seed)} for seed in seeds]
    return pd.DataFrame(rows, columns=list(EPISODE_COLUMNS))
