"""Q-table conversion (paper §III-D): query a trained model on every one of the 2560 states.

The dense networks see the one-hot vector, once; the spiking ones one Poisson realisation drawn
from a recorded ``encoding_seed`` (the paper's text), so the stochasticity of spike generation ends
at this table. ``encoding_draws`` > 1 is the authors' conversion (their ``load_from_model`` averages
each state's Q-values over 10 encodings): the mean of that many successive realisations drawn from
the same seeded generator, the first of them the one-draw table's.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..agents.networks import QNetwork, SpikingNetwork, build_network
from ..artefacts import rebuild_hint, wrong_kind
from ..env import state as state_codec
from ..errors import ArtefactError


def load_model(model_path: str | Path, agent: str | None = None) -> dict[str, Any]:
    """Read a ``model.pt`` written by :func:`qspirl.training.trainer.train`, with errors that name the fix.

    ``agent`` is the agent the caller expects; by default the one its pipeline path names
    (``results/runs/{env}/{agent}/…``), so a model of another agent is refused, not converted.
    """
    path = Path(model_path)
    if not path.exists():
        raise ArtefactError(f"{path} is missing: {rebuild_hint(path, missing=True)}")
    if message := wrong_kind(path, "model", "a trained model (model.pt)"):
        raise ArtefactError(message)
    try:
        payload = torch.load(path, weights_only=False)
    except Exception as exc:  # torch raises many kinds for a truncated or foreign file
        raise ArtefactError(f"{path} is not a readable model ({exc}): {rebuild_hint(path)}") from exc
    if not isinstance(payload, dict) or "agent" not in payload or not ({"table", "state_dict"} & set(payload)):
        raise ArtefactError(f"{path} is not a qspirl model.pt (no agent and weights): {rebuild_hint(path)}")
    expected = agent or _path_agent(path)
    if expected is not None and payload["agent"] != expected:
        raise ArtefactError(
            f"{path} holds a {payload['agent']} model where a {expected} model belongs: {rebuild_hint(path)}"
        )
    return payload


def _path_agent(path: Path) -> str | None:
    """The agent a pipeline run path names (``results/runs/{env}/{agent}/{cfg}/seed{n}/…``), else None."""
    match = re.search(r"(?:^|/)results/runs/[^/]+/([^/]+)/[^/]+/seed\d+/[^/]+$", path.as_posix())
    return match.group(1) if match else None


def network_from_payload(payload: Mapping[str, Any]) -> QNetwork:
    """Rebuild the trained network stored in a model payload."""
    network = build_network(payload["agent"], payload["hparams"])
    network.load_state_dict(payload["state_dict"])
    return network.eval()


def on_every_state(query: Callable[[torch.Tensor, torch.Generator], torch.Tensor], encoding_seed: int) -> torch.Tensor:
    """``query(states, generator)`` on the one-hot vectors of every state, in canonical order, without
    gradients; the generator, seeded by ``encoding_seed``, draws the spiking networks' one Poisson realisation."""
    generator = torch.Generator().manual_seed(encoding_seed)
    states = torch.from_numpy(np.array(state_codec.one_hot_table()))
    with torch.no_grad():
        return query(states, generator)


def table_from_network(network: QNetwork, encoding_seed: int, encoding_draws: int = 1) -> np.ndarray:
    """Q(s, ·) for every state index, in canonical order; for spiking networks the mean over
    ``encoding_draws`` Poisson realisations (one by default), dense ones queried once."""
    if encoding_draws < 1:
        raise ValueError(f"encoding_draws is {encoding_draws}; a Q-table needs at least one encoding draw")
    draws = encoding_draws if isinstance(network, SpikingNetwork) else 1

    def query(states: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        tables = [network(states, generator=generator).double() for _ in range(draws)]
        return tables[0] if draws == 1 else torch.stack(tables).mean(dim=0)

    return on_every_state(query, encoding_seed).numpy()


def build_qtable(
    model_path: str | Path, encoding_seed: int, agent: str | None = None, encoding_draws: int = 1
) -> np.ndarray:
    """The (2560, 5) table of a trained model (the tabular agent's own table, or its network's)."""
    payload = load_model(model_path, agent)
    if payload["agent"] == "qtable":
        return payload["table"].double().numpy()
    return table_from_network(network_from_payload(payload), encoding_seed, encoding_draws)
