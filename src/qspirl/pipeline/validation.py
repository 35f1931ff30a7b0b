"""Loading a config with its checks: the JSON schema, then what relates fields across sections.

The schema checks types, ranges, enums and keys; :func:`validate_config` checks what a schema cannot
(agents against candidates, sizes against :class:`~qspirl.env.grid.EnvConfig`, seed sets against each
other, the ledger's variants, the hardware backend's name). It sits above :mod:`.config` and
:mod:`.variants`, which it checks together.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ..constants import SKIP_BACKEND
from ..errors import ConfigError
from ..hardware.backend_names import check_backend
from ..training.config import TrainConfig
from .config import (
    ENVS_KEY,
    SCHEMA_PATH,
    candidates,
    default_schema_path,
    env_config_of,
    merge_configs,
    read_yaml,
    seed_range,
    train_config_of,
)
from .variants import Variant, parse_variants


def load_config(*paths: str | Path, schema: str | Path | None = None) -> dict[str, Any]:
    """Read and merge YAML config files in order, fill the schema's defaults, and validate the result.

    The schema is ``schema`` or :func:`default_schema_path` of the first file; without one the config
    is refused, as its types and ranges would go unchecked.
    """
    if not paths:
        raise ConfigError("load_config needs at least one config file, e.g. config/config.yaml")
    layers = []
    for path in paths:
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"config file {path} does not exist")
        layers.append(read_yaml(path))
    config = merge_configs(*layers)
    schema_path = Path(schema) if schema is not None else default_schema_path(paths[0])
    if not schema_path.exists():
        raise ConfigError(
            f"no config schema at {schema_path}; pass load_config(..., schema=<the repository's {SCHEMA_PATH}>)"
        )
    apply_schema(config, schema_path)
    validate_config(config)
    return config


def apply_schema(config: dict[str, Any], schema_path: str | Path) -> None:
    """Validate against the JSON schema (YAML) and fill its defaults in place, as Snakemake's ``validate``."""
    import jsonschema
    from jsonschema import Draft202012Validator, validators

    schema = yaml.safe_load(Path(schema_path).read_text())
    validate_properties = Draft202012Validator.VALIDATORS["properties"]

    def set_defaults(
        validator: Any, properties: Mapping[str, Any], instance: Any, subschema: Mapping[str, Any]
    ) -> Iterator[Any]:
        """Fill each property's default before validating it (jsonschema's FAQ recipe)."""
        for name, prop in properties.items():
            if "default" in prop and isinstance(instance, dict):
                instance.setdefault(name, copy.deepcopy(prop["default"]))
        yield from validate_properties(validator, properties, instance, subschema)

    validator = validators.extend(Draft202012Validator, {"properties": set_defaults})(schema)
    try:
        validator.validate(config)
    except jsonschema.ValidationError as exc:
        where = "".join(f"[{part!r}]" for part in exc.absolute_path) or " (top level)"
        # oneOf/anyOf: say why each alternative fails, e.g. "0 is less than the minimum of 1; … 'null'"
        reasons = "; ".join(dict.fromkeys(error.message for error in exc.context))
        hint = OVERLAY_HINT if isinstance(exc.instance, str) and _wants_no_string(exc) else ""
        if exc.validator == "required" and not exc.absolute_path:
            hint = INCOMPLETE_HINT
        raise ConfigError(f"config{where}: {exc.message}" + (f" ({reasons})" if reasons else "") + hint) from None


#: Why a mapping arrived as a string: Snakemake's ``--config key=value`` parses top-level values only.
OVERLAY_HINT = (
    "; a nested value given with snakemake --config arrives as a string: put it in an overlay file and "
    "pass --configfile config/config.yaml YOURS.yaml (config/README.md, Overlays)"
)


#: Why a whole section is missing: an overlay was given alone, without the config it overlays.
INCOMPLETE_HINT = (
    "; an overlay alone is not a config: list config/config.yaml first and the overlay after it "
    "(qspirl train --config config/config.yaml --config YOURS.yaml; config/README.md, Overlays)"
)


def _wants_no_string(error: Any) -> bool:
    """Whether a schema error is a type error whose expected types (a number, a mapping, …) exclude strings."""
    expected = error.validator_value
    return error.validator == "type" and "string" not in ([expected] if isinstance(expected, str) else expected)


def validate_config(config: Mapping[str, Any]) -> None:
    """Reject a config no pipeline can run, naming the bad key and the fix.

    ``config`` has passed the schema (:func:`apply_schema`, or Snakemake's ``validate``), so its
    types, ranges and enums are right and every section is present; this checks what a schema cannot.
    """
    agents = _check_agents(config)
    sizes = _check_envs(config)
    train_config = train_config_of(config)
    _check_seed_sets(config, train_config)
    for size in sizes:
        for agent in agents:
            if not candidates(config, size, agent):
                raise ConfigError(
                    f"candidates.{agent} has no candidate for env {size}; add an entry without "
                    f"'{ENVS_KEY}' or one whose '{ENVS_KEY}' lists {size}"
                )
    _check_figures(config, agents)
    ablation_variants(config)
    check_backend(config["hardware"]["backend"])
    _check_conversion(config)


def _check_conversion(config: Mapping[str, Any]) -> None:
    """A Q-table averaged over several encodings has no one circuit input per state for the hardware run."""
    draws = int(config["qtable"]["encoding_draws"])
    if draws > 1 and config["hardware"]["backend"] != SKIP_BACKEND:
        raise ConfigError(
            f"qtable.encoding_draws is {draws}, but the hardware run replays one Poisson realisation per state; "
            "set hardware.backend: none, or qtable.encoding_draws: 1"
        )


def _check_agents(config: Mapping[str, Any]) -> list[str]:
    """Every configured agent has candidates and a training budget."""
    agents = list(config["agents"])
    for section, mapping in (("candidates", config["candidates"]), ("resources.train", config["resources"]["train"])):
        for agent in agents:
            if agent not in mapping:
                raise ConfigError(f"{section} has no entry for agent {agent!r}; add {section}.{agent}")
    return agents


def _check_envs(config: Mapping[str, Any]) -> list[int]:
    """Every size builds an EnvConfig; per-size overrides name configured sizes."""
    sizes = [int(size) for size in config["envs"]]
    for size in (int(size) for size in config["env_by_size"]):
        if size not in sizes:
            raise ConfigError(
                f"env_by_size.{size} names a size that is not in envs {sizes}; add it or remove the entry"
            )
    for size in sizes:
        env_config_of(config, size)
    return sizes


def _check_seed_sets(config: Mapping[str, Any], train_config: TrainConfig) -> None:
    """Validation, test and the training environment seeds are pairwise disjoint.

    Runs whose training episodes share environment seeds (``train.episode_seeds: shared``, the
    default) form one set; with ``per_run`` every run has its own, which must not overlap either.
    """
    seeds = config["seeds"]
    named: list[tuple[str, range]] = [
        ("seeds.validation", seed_range(seeds, "validation")),
        ("seeds.test", seed_range(seeds, "test")),
    ]
    training: dict[range, list[int]] = {}
    for seed in seeds["train"]:
        first = train_config.env_seed(seed, 0)
        training.setdefault(range(first, first + train_config.episodes), []).append(seed)
    for episodes, runs in training.items():
        named.append((f"seeds.train run(s) {runs} (environment seeds {_span(episodes)})", episodes))
    for (name_a, a), (name_b, b) in itertools.combinations(named, 2):
        if a.start < b.stop and b.start < a.stop:
            both = range(max(a.start, b.start), min(a.stop, b.stop))
            raise ConfigError(
                f"{name_a} and {name_b} overlap in {len(both)} seed(s) ({_span(both)}); choose disjoint seed "
                f"sets (training episode k of run r uses environment seed {_seed_rule(train_config)})"
            )
    for seed in seeds["train"]:  # the library also keeps the paper's validation and test seeds free
        try:
            train_config.check_seeds(seed)
        except ConfigError as exc:
            raise ConfigError(f"seeds.train: {exc}") from exc
    hardware = config["hardware"]
    if hardware["backend"] != "none" and hardware["seed"] not in named[1][1]:
        raise ConfigError(f"hardware.seed={hardware['seed']} is not a test seed; choose one of {_span(named[1][1])}")


def _seed_rule(train_config: TrainConfig) -> str:
    """How a training episode's environment seed is formed, in words."""
    if train_config.episode_seeds == "shared":
        return "k (train.episode_seeds: shared)"
    return f"{train_config.seed_stride}·r + k (train.episode_seeds: per_run)"


def _check_figures(config: Mapping[str, Any], agents: Sequence[str]) -> None:
    """The trajectory figure shows a configured agent."""
    agent = config["figures"]["trajectory_agent"]
    if agent not in agents:
        raise ConfigError(
            f"figures.trajectory_agent={agent!r} is not a configured agent; choose one of {', '.join(agents)}"
        )


def _span(seeds: range) -> str:
    """'first..last' of a seed range."""
    return f"{seeds.start}..{seeds.stop - 1}"


def ablation_variants(config: Mapping[str, Any]) -> list[Variant]:
    """The validated variants of the ``ablation`` section (none when it is empty)."""
    return parse_variants(config)
