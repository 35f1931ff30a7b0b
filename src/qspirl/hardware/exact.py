"""The classical parts of the QSNN and its exact branch: what the hardware run computes on the CPU.

The spiking part is not re-sampled: the circuit inputs of all 2560 states are drawn once, from the
Q-table's encoding seed and in its order (by :func:`qspirl.training.conversion.on_every_state`, as the Q-table
conversion of paper §III-D draws them), so the exact branch recorded beside the backend's reproduces
the Q-table's rows and every difference between the two branches is the backend's.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import torch

from ..agents.networks import QSNN, QNetwork
from ..artefacts import read_json
from ..errors import ArtefactError
from ..evaluation.selection import winner_file
from ..training.conversion import load_model, network_from_payload, on_every_state
from ..training.qtable import load_qtable


def check_qsnn(network: QNetwork) -> QSNN:
    """Return the network if it is a QSNN, else an ArtefactError naming what was given."""
    if not isinstance(network, QSNN):
        raise ArtefactError(f"the hardware run needs a trained QSNN, got a {network.agent} model")
    return network


@dataclass(frozen=True)
class SelectedModel:
    """The selected run's model file, its rebuilt network, and the Q-table converted from it."""

    model: str
    network: QNetwork
    table: np.ndarray
    encoding_seed: int


def load_selected(runs: Iterable[tuple[str, int]], models: Iterable[str], selection: str, table: str) -> SelectedModel:
    """Pick the winner of ``selection`` among the candidate ``runs`` (aligned with ``models``) and load it."""
    model = winner_file(read_json(selection), runs, models)
    q, meta = load_qtable(table)
    return SelectedModel(model, network_from_payload(load_model(model)), q, meta["encoding_seed"])


def circuit_inputs(network: QSNN, encoding_seed: int) -> torch.Tensor:
    """The VQC inputs (2560, q) of every state: one Poisson realisation, drawn as the Q-table's."""
    return on_every_state(network.circuit_inputs, encoding_seed)


def exact_outputs(network: QSNN, rates: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """⟨Z_i⟩ (2560, q) and Q (2560, 5) of the exact simulator for every state, as the Q-table computed them."""
    with torch.no_grad():
        expvals = network.vqc(rates)
        return expvals.double().numpy(), network.head(expvals).double().numpy()


def head_qs(network: QSNN, expvals: np.ndarray) -> np.ndarray:
    """Q-values (n, 5) of measured ⟨Z⟩ vectors (n, q), through the classical layers after the circuit."""
    dtype = next(network.parameters()).dtype
    with torch.no_grad():
        return network.head(torch.as_tensor(expvals, dtype=dtype)).double().numpy()


def head_q(network: QSNN, expvals: np.ndarray) -> np.ndarray:
    """Q-values (5,) of one measured ⟨Z⟩ vector (q,)."""
    return head_qs(network, np.asarray(expvals)[None])[0]


def check_matches_table(q_exact: np.ndarray, table: np.ndarray, tolerance: float = 1e-5) -> None:
    """The exact branch must be the Q-table's network (up to float32 rounding), else ArtefactError."""
    if q_exact.shape != table.shape or not np.allclose(q_exact, table, rtol=tolerance, atol=tolerance):
        worst = float(np.max(np.abs(q_exact - table))) if q_exact.shape == table.shape else math.nan
        raise ArtefactError(
            f"the model's exact Q-values differ from the Q-table (max |ΔQ| = {worst:.3g}); the model and "
            "the table do not belong together, or the encoding seed differs: rerun the qtable rule"
        )


def network_angles(network: QSNN) -> tuple[np.ndarray, np.ndarray]:
    """The trained VQC's ``scaling`` and ``weights`` as float64 arrays (L, q, 3)."""
    return (network.vqc.scaling.detach().double().numpy(), network.vqc.weights.detach().double().numpy())
