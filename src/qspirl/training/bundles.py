"""Which training runs can share one process (a bundle) and in what groups the workflow trains them.

Light (no torch): the workflow plans its bundles from the config. A bundle trains K runs of one
agent in lockstep (:func:`qspirl.training.trainer.train_bundle`): their networks are stacked along a
leading run axis, so they must share every shape-giving hyperparameter; what only changes numbers
(the seed, the encoder's f_max and Δt, the time constants, the dense activation) may differ per run
(:data:`PER_RUN_FIELDS`). A run's artefacts do not depend on the bundle it trained in
(tests/unit/training/test_bundle.py), so bundling is a matter of speed only.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..agents.hparams import build_params
from ..errors import ConfigError

#: Hyperparameters that may differ between the runs of one bundle (all others must be equal).
PER_RUN_FIELDS: tuple[str, ...] = ("f_max", "dt", "tau_mem", "tau_syn", "activation")


@dataclass(frozen=True)
class RunSpec:
    """One training run: the agent, its hyperparameters, the run seed and its output directory."""

    agent: str
    hparams: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 1
    out_dir: Path = Path(".")

    @classmethod
    def from_params(cls, run: Mapping[str, Any]) -> RunSpec:
        """The run a rule's ``runs`` param names: a mapping of agent, hparams, seed and out_dir."""
        return cls(run["agent"], run["hparams"], int(run["seed"]), Path(run["out_dir"]))

    def resolved(self) -> dict[str, Any]:
        """The hyperparameters with every default filled (what the run records)."""
        return build_params(self.agent, self.hparams).to_dict()


def bundle_key(agent: str, hparams: Mapping[str, Any] | None) -> tuple[Any, ...]:
    """What runs must share to train in one bundle: the agent and every resolved hyperparameter but
    :data:`PER_RUN_FIELDS`."""
    resolved = build_params(agent, hparams).to_dict()
    return (agent, *sorted((name, value) for name, value in resolved.items() if name not in PER_RUN_FIELDS))


def check_bundle(runs: Sequence[RunSpec]) -> None:
    """Raise ConfigError unless ``runs`` is a non-empty bundle of compatible runs with distinct directories."""
    if not runs:
        raise ConfigError("a training bundle needs at least one run")
    keys = {bundle_key(run.agent, run.hparams) for run in runs}
    if len(keys) > 1:
        raise ConfigError(
            f"runs of one bundle must share the agent and every hyperparameter but {', '.join(PER_RUN_FIELDS)}; "
            f"got {len(keys)} different ones: train them in separate bundles"
        )
    dirs = [Path(run.out_dir).resolve() for run in runs]
    if len(set(dirs)) < len(dirs):
        raise ConfigError("two runs of one bundle write the same directory; give each run its own out_dir")


def group_bundles(runs: Iterable[RunSpec], size: int) -> list[list[RunSpec]]:
    """``runs`` split into bundles of at most ``size`` compatible runs, in the order given.

    Runs are grouped by :func:`bundle_key` (groups ordered by their first run) and each group is cut
    into consecutive chunks, so appending runs to the end of a list changes only its last bundle.
    """
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ConfigError(f"train.bundle={size!r} must be an integer >= 1")
    groups: dict[tuple[Any, ...], list[RunSpec]] = {}
    for run in runs:
        groups.setdefault(bundle_key(run.agent, run.hparams), []).append(run)
    return [members[i : i + size] for members in groups.values() for i in range(0, len(members), size)]
