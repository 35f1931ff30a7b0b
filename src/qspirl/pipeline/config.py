"""The pipeline configuration: load, validate and expand it, with or without Snakemake.

A config is a plain mapping (see ``config/config.yaml``; every key is listed in ``config/README.md``).
Its types, ranges, enums and known keys are the JSON schema's (``config/schema/config.schema.yaml``,
:func:`~.validation.apply_schema`); :func:`~.validation.validate_config` does the checks a schema cannot: agents and
hyperparameters against the library, every size against :class:`~qspirl.env.grid.EnvConfig`, seed sets
against each other and against the training seeds ``train_config.env_seed(r, k)`` (k < episodes).
Candidates are grids: a list value in a candidate is the list of values to search, so one entry can
stand for 540 configurations; :func:`candidates` expands them into readable, stable config ids such
as ``fmax100-T10-dt0.2-tm0.02-ts0.01``, ``act-relu`` or ``tabular``.
"""

from __future__ import annotations

import copy
import itertools
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from ..agents.hparams import build_params
from ..env.grid import EnvConfig
from ..errors import ConfigError
from ..training.config import TrainConfig

# fmt: off
#: Short names of hyperparameters in config ids, in the order they appear there.
ID_NAMES: dict[str, str] = {
    "f_max": "fmax", "num_steps": "T", "dt": "dt", "tau_mem": "tm", "tau_syn": "ts",
    "activation": "act", "hidden": "h", "quantum_backend": "qb", "n_qubits": "q", "n_layers": "L",
}
# fmt: on
#: The JSON schema of every config, relative to the repository root.
SCHEMA_PATH: Path = Path("config/schema/config.schema.yaml")
#: Config id of a candidate without hyperparameters (the tabular agent).
EMPTY_ID: str = "tabular"
#: The key of a candidate entry that restricts it to some environment sizes.
ENVS_KEY: str = "envs"
#: ``train`` keys that set how the workflow trains, not what a run is: no fields of TrainConfig, and
#: left out of a run's train config, so changing them reruns nothing (docs/pipeline.md).
WORKFLOW_TRAIN_KEYS: tuple[str, ...] = ("bundle", "twins")
_ID_CHARS = re.compile(r"^[A-Za-z0-9.+_-]+$")


class Run(NamedTuple):
    """One training job: environment size, agent, config id and training seed."""

    env: int
    agent: str
    config: str
    seed: int


# ----------------------------------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------------------------------


def merge_configs(base: Mapping[str, Any], *overlays: Mapping[str, Any]) -> dict[str, Any]:
    """Merge overlays into ``base`` the way Snakemake merges ``--configfile``s: mappings deeply, others replaced."""
    merged = copy.deepcopy(dict(base))
    for overlay in overlays:
        for key, value in overlay.items():
            if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
                merged[key] = merge_configs(merged[key], value)
            else:
                merged[key] = copy.deepcopy(value)
    return merged


def read_yaml(path: Path) -> dict[str, Any]:
    """One config file's mapping, or a ConfigError naming the file and line of a YAML error."""
    try:
        layer = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ConfigError(f"{where}: not valid YAML: {problem} (an indentation, a ':' or a quote is off)") from None
    if not isinstance(layer, dict):
        raise ConfigError(f"{path} holds a {type(layer).__name__}, not a mapping of keys (train:, envs:, …)")
    return layer


def default_schema_path(config_path: str | Path) -> Path:
    """The schema beside a config file, ``<config dir>/schema/config.schema.yaml``, else the source
    tree's (``config/schema/`` of the checkout this module lies in), which the caller checks exists."""
    beside = Path(config_path).parent / SCHEMA_PATH.relative_to("config")
    return beside if beside.exists() else Path(__file__).resolve().parents[3] / SCHEMA_PATH


# ----------------------------------------------------------------------------------------------
# Derived values
# ----------------------------------------------------------------------------------------------


def env_config_of(config: Mapping[str, Any], size: int) -> EnvConfig:
    """The environment of side ``size``: the defaults (docs/choices.md), then ``env``, then
    ``env_by_size.<size>``."""
    by_size = {int(key): value for key, value in (config.get("env_by_size") or {}).items()}
    overrides = {**(config.get("env") or {}), **(by_size.get(int(size)) or {})}
    try:
        return EnvConfig.from_dict({"size": int(size), **overrides})
    except ConfigError as exc:
        raise ConfigError(
            f"envs: size {size} is not usable ({exc}); for a size without default obstacle counts add "
            f"env_by_size: {{{size}: {{n_static: N, n_dynamic: M}}}}"
        ) from exc


def train_config_of(config: Mapping[str, Any]) -> TrainConfig:
    """The training hyperparameters: the defaults (docs/choices.md) overridden by ``train`` (less
    :data:`WORKFLOW_TRAIN_KEYS`, which no run depends on)."""
    train = config.get("train") or {}
    return TrainConfig.from_dict({key: value for key, value in train.items() if key not in WORKFLOW_TRAIN_KEYS})


def seed_range(seeds: Mapping[str, Any], name: str) -> range:
    """The seeds of set ``name`` ('validation' or 'test'): ``first`` … ``first + count − 1``."""
    return range(seeds[name]["first"], seeds[name]["first"] + seeds[name]["count"])


def seed_list(config: Mapping[str, Any], name: str) -> list[int]:
    """The seeds of set ``name`` ('validation' or 'test') of a config, in order."""
    return list(seed_range(config["seeds"], name))


def config_id(hparams: Mapping[str, Any]) -> str:
    """Readable, stable id of one candidate: known names first in a fixed order, then the rest sorted."""
    if not hparams:
        return EMPTY_ID
    order = list(ID_NAMES) + sorted(set(hparams) - set(ID_NAMES))
    parts = [_id_part(ID_NAMES.get(name, name.replace("_", "")), hparams[name]) for name in order if name in hparams]
    text = "-".join(parts)
    if not _ID_CHARS.match(text):
        raise ConfigError(f"candidate {dict(hparams)} gives config id {text!r}, which is not a safe path name")
    return text


def _id_part(short: str, value: Any) -> str:
    """'fmax100', 'dt0.2' for numbers; 'act-relu' for words."""
    if isinstance(value, bool):
        return f"{short}-{str(value).lower()}"
    if isinstance(value, int | float):
        return f"{short}{value:g}"
    return f"{short}-{value}"


def expand_entry(entry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """All hyperparameter combinations of one candidate entry (a list value is a set to search)."""
    grid = {key: value for key, value in entry.items() if key != ENVS_KEY}
    names = list(grid)
    axes = [value if isinstance(value, list) else [value] for value in grid.values()]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*axes)]


def candidates(config: Mapping[str, Any], size: int, agent: str) -> dict[str, dict[str, Any]]:
    """Config id → hyperparameters of every candidate of ``agent`` at env ``size``, sorted by id."""
    found: dict[str, dict[str, Any]] = {}
    for index, entry in enumerate(config["candidates"].get(agent) or []):
        if ENVS_KEY in entry and int(size) not in [int(s) for s in entry[ENVS_KEY]]:
            continue
        for hparams in expand_entry(entry):
            try:
                build_params(agent, hparams)
            except ConfigError as exc:
                raise ConfigError(f"candidates.{agent}[{index}]: {exc}") from exc
            cid = config_id(hparams)
            if cid in found:
                raise ConfigError(
                    f"candidates.{agent} lists config {cid} twice for env {size}; list each candidate once"
                )
            found[cid] = hparams
    return dict(sorted(found.items()))


def runs(config: Mapping[str, Any]) -> list[Run]:
    """Every training job the config asks for, in a stable order."""
    return [
        Run(int(size), agent, cid, int(seed))
        for size in config["envs"]
        for agent in config["agents"]
        for cid in candidates(config, size, agent)
        for seed in config["seeds"]["train"]
    ]


def search_space(config: Mapping[str, Any], agents: Iterable[str]) -> dict[str, list[Any]]:
    """Hyperparameter name → values searched for any configured one of ``agents``, in any env."""
    values: dict[str, list[Any]] = {}
    for agent in agents:
        if agent not in config["agents"]:
            continue
        for entry in config["candidates"].get(agent) or []:
            sizes = [int(s) for s in entry.get(ENVS_KEY, config["envs"])]
            if not set(sizes) & {int(s) for s in config["envs"]}:
                continue
            for hparams in expand_entry(entry):
                for name, value in hparams.items():
                    seen = values.setdefault(name, [])
                    if value not in seen:
                        seen.append(value)
    return {name: _ordered(found) for name, found in values.items()}


def _ordered(values: list[Any]) -> list[Any]:
    """Numbers sorted; words in the order the config first lists them (relu, tanh, sigmoid)."""
    if all(isinstance(value, int | float) and not isinstance(value, bool) for value in values):
        return sorted(values)
    return values
