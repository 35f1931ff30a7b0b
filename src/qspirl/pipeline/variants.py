"""The variants of the reproduction ledger: each flips one choice where the paper is silent.

A *variant* flips one switch from the configuration's default (``ablation.variants`` in
``config/ablation.yaml``): an ``env``, ``train`` or ``hparams`` switch retrains the configured
agents on every training seed; ``qtable.encoding_draws`` converts the default runs' models again
and plays the new tables; ``evaluate.mask_invalid`` reads the default runs' test episodes of the
other greedy protocol (every evaluation plays both); ``selection.unit: run`` reports, of the default
runs, the single run that is best on the validation seeds (as the paper's
one-run-per-configuration search would pick among seeds), and ``selection.split: test`` the one
best on the test seeds themselves (how much selecting on the reported layouts flatters them).
Every variant is evaluated on the configured test layouts (by default the paper's 100);
:mod:`qspirl.pipeline.ledger` compares them with the default. This module stays light (the config, the
environment and the networks' hyperparameters): :func:`qspirl.pipeline.validation.validate_config` calls it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from typing import Any, NamedTuple

from ..agents.hparams import build_params
from ..errors import ConfigError, reject_unknown_keys
from .config import candidates, env_config_of, train_config_of

#: The name of the default configuration's runs in the ledger and in results/ablation/.
BASELINE: str = "default"
#: Sections a switch may live in, and those whose switches retrain.
SECTIONS: tuple[str, ...] = ("env", "train", "hparams", "qtable", "evaluate", "selection")
TRAINED: tuple[str, ...] = ("env", "train", "hparams")
#: Switches of the evaluation and the selection that a variant may flip, with their values.
PROTOCOL_SWITCHES: dict[str, tuple[Any, ...]] = {
    "evaluate.mask_invalid": (True, False),
    "selection.unit": ("config", "run"),
    "selection.split": ("validation", "test"),
}
#: Switches of the Q-table conversion (a whole number of encoding draws, at least one).
CONVERSION_SWITCHES: tuple[str, ...] = ("qtable.encoding_draws",)


class Variant(NamedTuple):
    """One flipped switch: ``section.field`` set to ``value``, for ``agents``."""

    switch: str
    value: Any
    agents: tuple[str, ...]

    @property
    def section(self) -> str:
        return self.switch.split(".", 1)[0]

    @property
    def field(self) -> str:
        return self.switch.split(".", 1)[1]

    @property
    def trains(self) -> bool:
        """Whether the variant retrains (its switch changes the environment, training or network)."""
        return self.section in TRAINED

    @property
    def converts(self) -> bool:
        """Whether the variant converts the default runs' models into Q-tables of its own."""
        return self.section == "qtable"

    @property
    def tested(self) -> bool:
        """Whether the variant has test episodes of its own: not the ``evaluate`` one (the default
        runs' episodes hold both protocols) nor the ``selection`` ones (they pick among the default runs)."""
        return self.section not in ("evaluate", "selection")

    @property
    def name(self) -> str:
        """A path-safe name, e.g. ``train.tau_schedule-per_episode`` or ``evaluate.mask_invalid-true``."""
        return f"{self.switch}-{value_text(self.value)}"


def value_text(value: Any) -> str:
    """A switch value as the config writes it (booleans in lower case)."""
    return str(value).lower() if isinstance(value, bool) else str(value)


def subject(config: Mapping[str, Any], env: int, agent: str) -> tuple[str, dict[str, Any]]:
    """The candidate an agent's variants retrain: its first config id at ``env`` and its hyperparameters."""
    cid, hparams = next(iter(candidates(config, env, agent).items()))
    return cid, dict(sorted(hparams.items()))


def default_value(config: Mapping[str, Any], variant: Variant) -> Any:
    """The value the switch has in ``config`` (for ``hparams``: in the first env's subject of the first agent)."""
    section, field = variant.section, variant.field
    if section == "env":
        return getattr(env_config_of(config, int(config["envs"][0])), field)
    if section == "train":
        return getattr(train_config_of(config), field)
    if section == "hparams":
        _, hparams = subject(config, int(config["envs"][0]), variant.agents[0])
        return getattr(build_params(variant.agents[0], hparams), field)
    return config[section][field]


def parse_variants(config: Mapping[str, Any]) -> list[Variant]:
    """The ``ablation.variants`` of a config, each checked to name a real switch that it really flips.

    A variant applies to the configured agents among its ``agents``; one with none of them is left out.
    """
    entries = (config.get("ablation") or {}).get("variants") or []
    variants: list[Variant] = []
    for index, entry in enumerate(entries):
        where = f"ablation.variants[{index}]"
        reject_unknown_keys(where, entry, {"switch", "value", "agents"})
        # Among the configured agents only, so that an overlay restricting `agents` needs no new variants.
        agents = tuple(agent for agent in entry.get("agents") or config["agents"] if agent in config["agents"])
        if not agents:
            continue
        variant = Variant(str(entry["switch"]), entry["value"], agents)
        if variant.section not in SECTIONS:
            raise ConfigError(f"{where}.switch={variant.switch!r}: the section must be one of {', '.join(SECTIONS)}")
        try:
            _check_applies(config, variant)
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f"{where}: {variant.switch}={variant.value!r} cannot be applied ({exc})") from exc
        if any(v.name == variant.name for v in variants):
            raise ConfigError(f"{where} repeats the variant {variant.name}; list each switch value once")
        variants.append(variant)
    return variants


def _check_applies(config: Mapping[str, Any], variant: Variant) -> None:
    """Build every config the variant changes; refuse a value that equals the default."""
    if variant.section in TRAINED:
        for env in config["envs"]:
            variant_env(config, int(env), variant)
            for agent in variant.agents:
                variant_hparams(config, int(env), agent, variant)
        variant_train(config, variant)
    elif variant.switch in CONVERSION_SWITCHES:
        if isinstance(variant.value, bool) or not isinstance(variant.value, int) or variant.value < 1:
            raise ConfigError("the number of encoding draws is a whole number, at least 1")
    elif variant.switch not in PROTOCOL_SWITCHES:
        raise ConfigError(f"protocol switches are {', '.join([*PROTOCOL_SWITCHES, *CONVERSION_SWITCHES])}")
    elif variant.value not in PROTOCOL_SWITCHES[variant.switch]:
        raise ConfigError(f"choose one of {PROTOCOL_SWITCHES[variant.switch]}")
    if variant.value == default_value(config, variant):
        raise ConfigError("it is the default already, so the variant would flip nothing")


def variant_env(config: Mapping[str, Any], env: int, variant: Variant) -> dict[str, Any]:
    """The resolved environment constants of a variant's training runs."""
    resolved = env_config_of(config, env)
    if variant.section == "env":
        resolved = resolved.with_(**{variant.field: variant.value})
    return resolved.to_dict()


def variant_train(config: Mapping[str, Any], variant: Variant) -> dict[str, Any]:
    """The resolved training hyperparameters of a variant's runs."""
    values = asdict(train_config_of(config))
    if variant.section == "train":
        values[variant.field] = variant.value
    return asdict(train_config_of({"train": values}))


def variant_hparams(config: Mapping[str, Any], env: int, agent: str, variant: Variant) -> dict[str, Any]:
    """The network hyperparameters of a variant's runs of ``agent`` (validated by the library)."""
    _, hparams = subject(config, env, agent)
    if variant.section == "hparams":
        hparams[variant.field] = variant.value
        allowed = build_params(agent, {}).to_dict()
        if variant.field not in allowed:
            raise ConfigError(f"agent {agent} has no hyperparameter {variant.field!r}; restrict the variant's agents")
        build_params(agent, hparams)
    return dict(sorted(hparams.items()))
