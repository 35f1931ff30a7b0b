"""The pipeline configuration: load, validate and expand it, with or without Snakemake.

A config is a plain mapping (see ``config/config.yaml``; every key is listed in ``config/README.md``).
Its types, ranges, enums and known keys are the JSON schema's (``config/schema/config.schema.yaml``,
:func:`apply_schema`); :func:`validate_config` does the checks a schema cannot: agents and
hyperparameters against the library, every size against :class:`~qspirl.env.EnvConfig`, seed sets
against each other and against the training seeds ``train_config.env_seed(r, k)`` (k < episodes).
Candidates are grids: a list value in a candidate is the list of values to search, so one entry can
stand for 540 configurations; :func:`candidates` expands them into readable, stable config ids such
as ``fmax100-T10-dt0.2-tm0.02-ts0.01``, ``act-relu`` or ``tabular``.
"""

from __future__ import annotations

import copy
import difflib
import functools
import importlib.util
import itertools
import os
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import yaml

from .env import EnvConfig
from .errors import ConfigError, CredentialsError
from .hparams import build_params
from .names import NOISELESS_BACKEND, SKIP_BACKEND
from .train_config import TrainConfig

if TYPE_CHECKING:
    from .ablation import Variant

#: Short names of hyperparameters in config ids, in the order they appear there.
ID_NAMES: dict[str, str] = {
    "f_max": "fmax", "num_steps": "T", "dt": "dt", "tau_mem": "tm", "tau_syn": "ts",
    "activation": "act", "hidden": "h", "quantum_backend": "qb", "n_qubits": "q", "n_layers": "L",
}  # fmt: skip
#: The JSON schema of every config, relative to the repository root.
SCHEMA_PATH: Path = Path("config/schema/config.schema.yaml")
#: Config id of a candidate without hyperparameters (the tabular agent).
EMPTY_ID: str = "tabular"
#: The key of a candidate entry that restricts it to some environment sizes.
ENVS_KEY: str = "envs"
#: How IBM Quantum backends are named (ibm_fez, ibm_torino, …); their names are checked by form only.
IBM_BACKEND = re.compile(r"ibm_[a-z]+")
#: The environment variables that hold the IBM Quantum credentials.
TOKEN_VAR: str = "QISKIT_IBM_TOKEN"
INSTANCE_VAR: str = "QISKIT_IBM_INSTANCE"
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
    return beside if beside.exists() else Path(__file__).resolve().parents[2] / SCHEMA_PATH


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
        raise ConfigError(f"config{where}: {exc.message}" + (f" ({reasons})" if reasons else "") + hint) from None


#: Why a mapping arrived as a string: Snakemake's ``--config key=value`` parses top-level values only.
OVERLAY_HINT = (
    "; a nested value given with snakemake --config arrives as a string: put it in an overlay file and "
    "pass --configfile config/config.yaml YOURS.yaml (config/README.md, Overlays)"
)


def _wants_no_string(error: Any) -> bool:
    """Whether a schema error is a type error whose expected types (a number, a mapping, …) exclude strings."""
    expected = error.validator_value
    return error.validator == "type" and "string" not in ([expected] if isinstance(expected, str) else expected)


# ----------------------------------------------------------------------------------------------
# Validation
# ----------------------------------------------------------------------------------------------
# The schema checks types, ranges, enums and keys; below only what relates fields (dataclasses keep their own).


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
    named: list[tuple[str, range]] = [("seeds.validation", seed_range(seeds, "validation")),
                                      ("seeds.test", seed_range(seeds, "test"))]  # fmt: skip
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
    """The training hyperparameters: the defaults (docs/choices.md) overridden by ``train``."""
    return TrainConfig.from_dict(dict(config.get("train") or {}))


def seed_range(seeds: Mapping[str, Any], name: str) -> range:
    """The seeds of set ``name`` ('validation' or 'test'): ``first`` … ``first + count − 1``."""
    return range(seeds[name]["first"], seeds[name]["first"] + seeds[name]["count"])


def seed_list(config: Mapping[str, Any], name: str) -> list[int]:
    """The seeds of set ``name`` ('validation' or 'test') of a config, in order."""
    return list(seed_range(config["seeds"], name))


def noisy_eval_enabled(hardware: Mapping[str, Any]) -> bool:
    """Whether the noisy Q-table evaluation runs: ``hardware.noisy_eval``, or if null, on local backends only.

    Null means off on an IBM backend: its 2560 circuits at 1024 shots would take ~15 min of QPU time.
    """
    backend = hardware.get("backend", "none")
    if backend == "none":
        return False
    choice = hardware.get("noisy_eval")
    return is_local_backend(backend) if choice is None else bool(choice)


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


def ablation_variants(config: Mapping[str, Any]) -> list[Variant]:
    """The validated variants of the ``ablation`` section (none when it is empty)."""
    from .ablation import parse_variants  # the ablation module builds on this one

    return parse_variants(config)


# ----------------------------------------------------------------------------------------------
# Hardware backends, checked when the workflow is planned (docs/reliability.md)
# ----------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def fake_backend_names() -> tuple[str, ...]:
    """The fake devices of qiskit-ibm-runtime's fake provider (``fake_fez``, ``fake_manila``, …), sorted.

    Read from the installed package's files without importing it (qiskit takes seconds to import and
    planning stays light): each fake device ``fake_<name>`` is ``fake_provider/backends/<name>/fake_<name>.py``.
    """
    spec = importlib.util.find_spec("qiskit_ibm_runtime")
    if spec is None or not spec.submodule_search_locations:
        return ()
    root = Path(next(iter(spec.submodule_search_locations))) / "fake_provider" / "backends"
    return tuple(sorted({path.stem for path in root.glob("*/fake_*.py") if path.stem == f"fake_{path.parent.name}"}))


def is_local_backend(backend: str) -> bool:
    """True for the backends simulated on this machine: noiseless Aer and the fake devices."""
    return backend == NOISELESS_BACKEND or backend in fake_backend_names()


def check_backend(backend: str) -> None:
    """``none``, ``aer``, a fake device of the fake provider, or an IBM name (``ibm_…``); else a ConfigError."""
    if backend in ("none", NOISELESS_BACKEND) or IBM_BACKEND.fullmatch(backend) or backend in fake_backend_names():
        return
    if backend.startswith("fake_"):
        close = difflib.get_close_matches(backend, fake_backend_names(), n=3) or ["fake_fez"]
        raise ConfigError(
            f"hardware.backend={backend!r} is not a fake device of qiskit-ibm-runtime's fake provider; did you "
            f"mean {', '.join(close)}? (all {len(fake_backend_names())}: {', '.join(fake_backend_names())})"
        )
    raise ConfigError(
        f"hardware.backend={backend!r} is unknown; choose a fake device (e.g. fake_fez, simulated here), "
        f"{NOISELESS_BACKEND} (noiseless), an IBM Quantum backend named ibm_<name> (e.g. ibm_fez), or none (skip)"
    )


def check_credentials(backend: str, environ: Mapping[str, str] = os.environ) -> None:
    """An IBM backend needs its token in the environment: a CredentialsError naming the variables if not."""
    if IBM_BACKEND.fullmatch(backend) and not environ.get(TOKEN_VAR):
        raise CredentialsError(
            f"hardware.backend is {backend!r}, an IBM Quantum backend, but {TOKEN_VAR} is not set: "
            f"export {TOKEN_VAR}=<your IBM Quantum API key> and {INSTANCE_VAR}=<your instance CRN or name>, "
            f"or set hardware.backend to fake_fez or {NOISELESS_BACKEND} (local) or none (skip)"
        )


def hardware_for(hardware: Mapping[str, Any], backend: str, environ: Mapping[str, str] = os.environ) -> dict[str, Any]:
    """The ``hardware`` section for a run on ``backend``, key-sorted; refused for a bad name or missing token.

    The hardware rules take it as a param, so the refusal comes while the DAG is built: before any
    job starts and before Snakemake removes any output.
    """
    check_backend(backend)
    check_credentials(backend, environ)
    return dict(sorted({**hardware, "backend": backend}.items()))
