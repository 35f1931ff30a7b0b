"""A twin run: one that another run trains to the bit (:func:`training_key`).

With ``neuron: norse`` f_max and Δt reach a spiking run only through their product, so a search grid
over both holds configurations that train the same weights (the paper's 12 (f_max, Δt) pairs are
8 products, and its products 20 and 40 both saturate the encoder: 7 trainings). The workflow trains
the first of them and writes each twin's run directory from it (``train.twins: copy``): the same
weights, log and summary, with the twin's own hyperparameters in its model and provenance, so every
later rule reads it as if the twin had trained. Its Q-table and validation episodes are copied too
(:func:`write_twin_table`, :func:`write_twin_episodes`): the conversion and the greedy episodes see
f_max and Δt only through the same encoder, so they are its source's to the bit as well
(tests/unit/training/test_twins.py), and the twin needs no jobs of its own.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..agents.hparams import build_params
from ..artefacts import atomic_path, parquet_meta, read_json, read_parquet, write_json, write_parquet
from ..errors import ArtefactError
from .bundles import RunSpec
from .qtable import load_qtable, save_qtable

#: The f_max·Δt from which an active channel of a one-hot state spikes at every step in float32, the
#: training dtype: 1 − e^(−c) rounds to 1 once e^(−c) < 2^−25 (half the spacing of float32 below
#: 1), and a uniform draw in [0, 1) is always below 1. The bound asks e^(−c) ≤ 2^−26 (c ≥ 18.02),
#: a margin for the last bit of expm1 (torch's float32 expm1 gives 1 from c = 17 on), so every rate
#: at or above it is the same encoder.
SATURATED_RATE: float = 26 * math.log(2)


def rate_key(f_max: float, dt: float) -> float | str:
    """The encoder's rate f_max·Δt as it reaches a run: the product, or ``"saturated"`` from
    :data:`SATURATED_RATE` on, where every active channel spikes at every step."""
    rate = f_max * dt
    return "saturated" if rate >= SATURATED_RATE else rate


def training_key(agent: str, hparams: Mapping[str, Any] | None) -> tuple[Any, ...]:
    """What decides a run's training to the bit besides its seed: the agent and every resolved
    hyperparameter, except that with ``neuron: norse`` f_max and Δt count only as :func:`rate_key`.

    That neuron integrates at Norse's fixed step whatever the encoder's Δt (qspirl.agents.spiking),
    so f_max and Δt reach a run only through the encoder's spike probability 1 − exp(−f_max·Δt·x),
    computed from the same floating-point product (qspirl.agents.encoding), which is 1 for every
    saturated rate: two configurations with equal keys and seeds train the same weights
    (tests/unit/training/test_twins.py).
    """
    resolved = build_params(agent, hparams).to_dict()
    if resolved.get("neuron") == "norse":
        resolved["f_max*dt"] = rate_key(resolved.pop("f_max"), resolved.pop("dt"))
    return (agent, *sorted(resolved.items()))


def twin_sources(runs: Iterable[RunSpec]) -> dict[Path, Path]:
    """Each run that an earlier run of ``runs`` trains to the bit (the same seed and
    :func:`training_key`), by its directory → that earlier run's directory."""
    first: dict[tuple[Any, ...], Path] = {}
    sources: dict[Path, Path] = {}
    for run in runs:
        key = (run.seed, training_key(run.agent, run.hparams))
        if key in first:
            sources[Path(run.out_dir)] = first[key]
        else:
            first[key] = Path(run.out_dir)
    return sources


def _copied_meta(meta: Mapping[str, Any], source: Path, **own: Any) -> dict[str, Any]:
    """A source file's provenance as its twin's copy carries it: the config with the twin's own
    entries (``own``: its hyperparameters, its input files), and ``twin_of`` naming the source."""
    return {**meta, "config": {**meta.get("config", {}), **own}, "twin_of": str(source)}


def write_twin(source: str | Path, twin: RunSpec) -> Path:
    """Write ``twin``'s model.pt, train_log.parquet and meta.json from the run in ``source``; the model's path.

    Refused when the source is not the twin's: another agent or seed, or another training key.
    Torch is imported here: planning imports this module for :func:`twin_sources`.
    """
    import torch

    from .conversion import load_model

    source = Path(source)
    payload = load_model(source / "model.pt", twin.agent)
    if payload["seed"] != twin.seed or training_key(twin.agent, payload["hparams"]) != training_key(
        twin.agent, twin.hparams
    ):
        raise ArtefactError(
            f"{source} does not train as {twin.out_dir} (another seed, or hyperparameters that change "
            "its training): rerun the twins rule after its source's train job"
        )
    # The trainer writes one provenance block into all three files; the twin's names its own config.
    meta = _copied_meta(payload["provenance"], source, hparams=twin.resolved())
    out = Path(twin.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_parquet(out / "train_log.parquet", read_parquet(source / "train_log.parquet"), meta)
    with atomic_path(out / "model.pt") as tmp:
        torch.save({**payload, "hparams": meta["config"]["hparams"], "provenance": meta}, tmp)
    summary = read_json(source / "meta.json").get("summary", {})
    write_json(out / "meta.json", {**meta, "summary": summary})
    return out / "model.pt"


def _check_written_from(source: Path, twin_dir: Path) -> None:
    """Refuse to copy a run's later files into a twin directory that :func:`write_twin` did not write from it."""
    if read_json(twin_dir / "meta.json").get("twin_of") != str(source):
        raise ArtefactError(
            f"{twin_dir} is not a twin written from {source}: rerun the twins rule after its source's jobs"
        )


def write_twin_table(source: str | Path, twin_dir: str | Path) -> Path:
    """Write the twin's qtable.npz from its source's: the same table, with the twin's model named in
    its provenance."""
    source, twin_dir = Path(source), Path(twin_dir)
    _check_written_from(source, twin_dir)
    table, meta = load_qtable(source / "qtable.npz")
    return save_qtable(twin_dir / "qtable.npz", table, _copied_meta(meta, source, model=str(twin_dir / "model.pt")))


def write_twin_episodes(source: str | Path, twin_dir: str | Path) -> Path:
    """Write the twin's val_episodes.parquet from its source's: the same rows, with the twin's
    Q-table named in its provenance."""
    source, twin_dir = Path(source), Path(twin_dir)
    _check_written_from(source, twin_dir)
    episodes, table = source / "val_episodes.parquet", str(twin_dir / "qtable.npz")
    meta = _copied_meta(parquet_meta(episodes), source, table=table)
    return write_parquet(twin_dir / "val_episodes.parquet", read_parquet(episodes), meta)
