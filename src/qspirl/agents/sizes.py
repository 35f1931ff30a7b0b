"""Each agent's number of trainable parameters from its hyperparameters' widths, without torch.

So that ``qspirl params`` answers at once: the networks' layer widths (docs/agents.md, "The
networks") give the count; tests/unit/pipeline/test_cli.py checks it against the built networks
(:func:`qspirl.agents.networks.parameter_counts`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..constants import NUM_ACTIONS
from ..env.state import NUM_STATES, ONE_HOT_DIM
from .hparams import NETWORK_AGENTS, build_params

#: Trainable angles per qubit and layer of the VQC: a scaling and a weight for each of its 3 rotations.
VQC_PER_QUBIT_LAYER = 2 * 3


def linear(width_in: int, width_out: int) -> int:
    """Weights and biases of one Linear layer."""
    return width_in * width_out + width_out


def parameter_count(agent: str, hparams: Mapping[str, Any] | None = None) -> int:
    """Trainable parameters of ``agent`` with ``hparams`` (Q-table: its entries)."""
    params = build_params(agent, dict(hparams or {}))
    if agent == "qtable":
        return NUM_STATES * NUM_ACTIONS
    h = params.hidden
    if agent in ("mlp", "snn"):
        return linear(ONE_HOT_DIM, h) + linear(h, h) + linear(h, NUM_ACTIONS)
    q = params.n_qubits
    circuit = VQC_PER_QUBIT_LAYER * params.n_layers * q
    return linear(ONE_HOT_DIM, h) + linear(h, q) + circuit + linear(q, h) + linear(h, NUM_ACTIONS)


def parameter_counts() -> dict[str, int]:
    """Every agent's count at its default hyperparameters."""
    return {agent: parameter_count(agent) for agent in ("qtable", *NETWORK_AGENTS)}
