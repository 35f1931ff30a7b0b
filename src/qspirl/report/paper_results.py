"""The paper's own reported numbers, as reference data to compare our results against.

The main table lives in the package data file ``qspirl/data/paper_results.csv``, transcribed from
Table ``tab:main_results`` of the paper *Q-SpiRL: Quantum Spiking Reinforcement Learning for
Adaptive Robot Navigation* (the file's header comment says so); the single hardware episode of its
Table ``tab:ibm_hardware`` is :data:`PAPER_HARDWARE`. These numbers are
for comparison only and must never enter our own result tables: frames from
:func:`load_paper_results` carry ``attrs["source"] == "paper"`` and :func:`is_reference` tells them
apart, so a consumer of our results can refuse them.
"""

from __future__ import annotations

from importlib import resources
from types import MappingProxyType
from typing import Any

import pandas as pd

#: Where the main table comes from, for captions and notes.
PAPER_SOURCE: str = (
    "Q-SpiRL: Quantum Spiking Reinforcement Learning for Adaptive Robot Navigation, Table tab:main_results"
)
#: Columns of the paper's main table, in order (SE over its 100 test episodes).
PAPER_COLUMNS: tuple[str, ...] = (
    "env",
    "agent",
    "sr",
    "sr_se",
    "spl",
    "spl_se",
    "pl",
    "pl_se",
    "tr",
    "tr_se",
    "n_episodes",
)
#: The paper's one hardware episode (20x20 QSNN on IBM ibm_fez, 1024 shots; Table tab:ibm_hardware).
PAPER_HARDWARE: MappingProxyType[str, Any] = MappingProxyType(
    {
        "source": "Q-SpiRL: Quantum Spiking Reinforcement Learning for Adaptive Robot Navigation, "
        "Table tab:ibm_hardware",
        "backend": "ibm_fez",
        "shots": 1024,
        "env": 20,
        "agent": "qsnn",
        "n_episodes": 1,
        "success": 1,
        "spl": 0.8189,
        "pl": 19.75,
        "tr": 0.692,
    }
)
_DATA_FILE: str = "paper_results.csv"
_SOURCE_ATTR: str = "source"
_REFERENCE: str = "paper"


def load_paper_results() -> pd.DataFrame:
    """The paper's main table (15 rows: env x agent), marked as reference data in ``attrs``."""
    with resources.files("qspirl").joinpath("data", _DATA_FILE).open("r", encoding="utf-8") as handle:
        table = pd.read_csv(handle, comment="#")
    table = table[list(PAPER_COLUMNS)].astype({"env": int, "agent": str, "n_episodes": int})
    table.attrs[_SOURCE_ATTR] = _REFERENCE
    return table


def is_reference(table: pd.DataFrame) -> bool:
    """True for a frame that holds the paper's numbers rather than ours."""
    return table.attrs.get(_SOURCE_ATTR) == _REFERENCE
