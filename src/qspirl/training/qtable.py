"""The Q-table (paper §III-D): its shape, its greedy policy and its ``.npz`` file.

Numpy only, so the rules that play or copy a table never import torch (about two seconds a job);
making one from a trained model is :mod:`qspirl.training.conversion`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..artefacts import atomic_path, rebuild_hint, wrong_kind
from ..constants import NUM_ACTIONS
from ..env import state as state_codec
from ..errors import ArtefactError

TABLE_SHAPE = (state_codec.NUM_STATES, NUM_ACTIONS)


def greedy_policy(table: np.ndarray) -> np.ndarray:
    """Row-wise argmax, first index on ties (numpy's argmax rule)."""
    return np.argmax(table, axis=1)


def save_qtable(path: str | Path, table: np.ndarray, meta: Mapping[str, Any]) -> Path:
    """Write the table and its metadata (encoding seed, provenance) as one ``.npz``, atomically."""
    _check_table(np.asarray(table), Path(path))
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, q=np.asarray(table, dtype=np.float64), meta=np.array(json.dumps(dict(meta), default=str)))
    return Path(path)


def load_qtable(path: str | Path) -> tuple[np.ndarray, dict[str, Any]]:
    """Read a table written by :func:`save_qtable`; a missing or malformed file is an ArtefactError."""
    path = Path(path)
    if not path.exists():
        raise ArtefactError(f"{path} is missing: {rebuild_hint(path, missing=True)}")
    if message := wrong_kind(path, "qtable", "a Q-table (.npz)"):
        raise ArtefactError(message)
    try:
        with np.load(path, allow_pickle=False) as data:
            table, meta = data["q"], json.loads(str(data["meta"]))
    except Exception as exc:  # zip, key and JSON errors all mean the same thing here
        raise ArtefactError(f"{path} is not a readable Q-table ({exc}): {rebuild_hint(path)}") from exc
    _check_table(table, path)
    return table, meta


def _check_table(table: np.ndarray, path: Path) -> None:
    """A Q-table is (2560, 5) and finite."""
    if table.shape != TABLE_SHAPE:
        raise ArtefactError(f"{path}: Q-table has shape {table.shape}, expected {TABLE_SHAPE}: {rebuild_hint(path)}")
    if not np.all(np.isfinite(table)):
        raise ArtefactError(
            f"{path}: Q-table holds NaN or infinite values: {rebuild_hint(path)}; if the rebuilt one does too, "
            "the model it comes from diverged: retrain it"
        )
