"""The reproduction ledger: every place where the paper is silent, and what flipping each choice changes.

A *variant* flips one switch from the configuration's default (``ablation.variants`` in
``config/ablation.yaml``): an ``env``, ``train`` or ``hparams`` switch retrains the configured
agents on every training seed; an ``evaluate`` switch replays the default runs' Q-tables under the
other protocol; ``selection.unit: run`` reports, of the default runs, the single run that is best
on the validation seeds (as the paper's one-run-per-configuration search would pick among seeds).
Every variant is evaluated on the configured test layouts (by default the paper's 100), and the
ledger reports per env × agent the mean test SR and SPL over the training seeds with a 95%
t-interval, and their difference from the default, paired by training seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from . import metrics
from .config import candidates, env_config_of, train_config_of
from .errors import ConfigError, reject_unknown_keys
from .models import build_params
from .report import AGENT_LABELS, format_interval
from .select import select_candidate
from .stats import seed_interval

#: The name of the default configuration's runs in the ledger and in results/ablation/.
BASELINE: str = "default"
#: Sections a switch may live in, and those whose switches retrain.
SECTIONS: tuple[str, ...] = ("env", "train", "hparams", "evaluate", "selection")
TRAINED: tuple[str, ...] = ("env", "train", "hparams")
#: Switches of the evaluation and the selection that a variant may flip.
PROTOCOL_SWITCHES: dict[str, tuple[Any, ...]] = {"evaluate.mask_invalid": (True, False), "selection.unit": ("config", "run")}
#: What the paper says and what the authors' public training code does, for each switch (see docs/ledger.md).
CHOICES: dict[str, tuple[str, str]] = {
    "env.layout": ("randomized obstacles; no sampling procedure (§III-A)",
                   "per-coordinate rejection sampling from default_rng(seed), then the diagonal, then dynamic obstacles"),
    "train.episode_seeds": ("silent", "episode k of every run on environment seed k"),
    "train.tau_schedule": ("Boltzmann with τ0 = 1, decay 0.999, τ_min = 0.05 (Table II); unit of the decay not said",
                           "decayed per environment step"),
    "train.explore_valid_only": ("Boltzmann over the actions (§III-C)", "softmax over the valid actions only"),
    "train.tabular_lr": ("learning rate 0.005 (Table II)", "the same 0.005 as the TD step size"),
    "env.obstacle_distance": ("d°_{t-1} - d°_t (Eq. reward)", "both distances to the obstacles after their move"),
    "env.goal_step_penalty": ("+100 at the goal; -0.1 per step", "the goal step gets +100 without the -0.1"),
    "train.spike_replay": ("silent", "each visited state encoded once; the spike train is stored and replayed"),
    "hparams.neuron": ("LIF with τ_mem, τ_syn, Δt (Table I)", "Norse LIFCell, integration step 1 ms whatever Δt"),
    "hparams.init": ("silent", "PyTorch's default initialisation"),
    "evaluate.mask_invalid": ("greedy policy (§III-E)", "greedy over the valid actions"),
    "selection.unit": ("one run per configuration (§III-C)", "one run per configuration"),
}  # fmt: skip
#: Columns of the ledger table, in order.
LEDGER_COLUMNS: tuple[str, ...] = (
    "switch", "value", "default", "paper", "authors", "env", "agent", "n_seeds",
    "sr_mean", "sr_low", "sr_high", "spl_mean", "spl_low", "spl_high",
    "delta_sr_mean", "delta_sr_low", "delta_sr_high", "delta_spl_mean", "delta_spl_low", "delta_spl_high",
)  # fmt: skip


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
    def name(self) -> str:
        """A path-safe name, e.g. ``train.tau_schedule-per_episode`` or ``evaluate.mask_invalid-false``."""
        value = str(self.value).lower() if isinstance(self.value, bool) else f"{self.value}"
        return f"{self.switch}-{value}"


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
    """The ``ablation.variants`` of a config, each checked to name a real switch that it really flips."""
    entries = (config.get("ablation") or {}).get("variants") or []
    variants: list[Variant] = []
    for index, entry in enumerate(entries):
        where = f"ablation.variants[{index}]"
        reject_unknown_keys(where, entry, {"switch", "value", "agents"})
        agents = tuple(entry.get("agents") or config["agents"])
        unknown = [agent for agent in agents if agent not in config["agents"]]
        if unknown:
            raise ConfigError(f"{where}.agents {unknown} are not configured agents; choose among {config['agents']}")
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
    elif variant.switch not in PROTOCOL_SWITCHES:
        raise ConfigError(f"protocol switches are {', '.join(PROTOCOL_SWITCHES)}")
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


# ----------------------------------------------------------------------------------------------
# The ledger
# ----------------------------------------------------------------------------------------------

Episodes = Mapping[tuple[str, int, str, int], pd.DataFrame]


def _per_seed(frames: Mapping[int, pd.DataFrame]) -> dict[int, dict[str, float]]:
    """Training seed → SR and SPL of its test episodes."""
    return {seed: {key: metrics.summarize(frame)[key] for key in ("sr", "spl")} for seed, frame in frames.items()}


def _interval_columns(prefix: str, values: Sequence[float]) -> dict[str, float]:
    """``{prefix}_mean/_low/_high`` of values across training seeds (t-interval)."""
    mean, low, high = seed_interval(values)
    return {f"{prefix}_mean": mean, f"{prefix}_low": low, f"{prefix}_high": high}


def _row(switch: str, value: Any, default: Any, env: int, agent: str,
         variant: Mapping[int, Mapping[str, float]], baseline: Mapping[int, Mapping[str, float]]) -> dict[str, Any]:  # fmt: skip
    """One ledger row: the variant's SR and SPL over its seeds and their difference from the default.

    Differences are paired by training seed (a seed the default lacks has no difference).
    """
    paper, authors = CHOICES.get(switch, ("", ""))
    row: dict[str, Any] = {"switch": switch, "value": _text(value), "default": _text(default), "paper": paper,
                           "authors": authors, "env": int(env), "agent": agent, "n_seeds": len(variant)}  # fmt: skip
    for metric in ("sr", "spl"):
        values = [variant[seed][metric] for seed in variant]
        row |= _interval_columns(metric, values)
        paired = [variant[seed][metric] - baseline[seed][metric] for seed in variant if seed in baseline]
        row |= _interval_columns(f"delta_{metric}", paired)
    return row


def _text(value: Any) -> str:
    """A switch value as the config writes it."""
    return str(value).lower() if isinstance(value, bool) else str(value)


def best_validation_seed(validation: Mapping[int, pd.DataFrame], threshold: float) -> int:
    """The training seed whose run the selection rule prefers on its own validation episodes."""
    summaries = {f"seed{seed:06d}": metrics.summarize(frame) for seed, frame in validation.items()}
    return int(select_candidate(summaries, threshold)["winner"].removeprefix("seed"))


def ledger_table(
    config: Mapping[str, Any],
    variants: Sequence[Variant],
    test: Episodes,
    validation: Mapping[tuple[int, str, int], pd.DataFrame],
) -> pd.DataFrame:
    """The ledger: the default's row and one row per variant × env × agent it applies to.

    ``test`` maps (variant name or :data:`BASELINE`, env, agent, training seed) to test episodes;
    ``validation`` maps (env, agent, seed) to the default runs' validation episodes (the
    ``selection.unit`` variant picks among them).
    """
    rows = []
    for env in (int(e) for e in config["envs"]):
        for agent in config["agents"]:
            base_frames = {seed: test[(BASELINE, env, agent, seed)] for (name, e, a, seed) in test
                           if (name, e, a) == (BASELINE, env, agent)}  # fmt: skip
            if not base_frames:
                continue
            baseline = _per_seed(base_frames)
            rows.append(_row("(default)", "", "", env, agent, baseline, {}))
            for variant in variants:
                if agent not in variant.agents:
                    continue
                if variant.switch == "selection.unit":
                    frames = {seed: validation[(env, agent, seed)] for seed in base_frames}
                    seed = best_validation_seed(frames, config["selection"]["threshold"])
                    chosen = {seed: baseline[seed]}
                    rows.append(_row(variant.switch, variant.value, default_value(config, variant), env, agent,
                                     chosen, {}))  # fmt: skip
                    rows[-1] |= _paired_to_mean(chosen[seed], baseline)
                    continue
                frames = {seed: test[(variant.name, env, agent, seed)] for seed in base_frames}
                rows.append(_row(variant.switch, variant.value, default_value(config, variant), env, agent,
                                 _per_seed(frames), baseline))  # fmt: skip
    order = {switch: index for index, switch in enumerate(["(default)", *(v.switch for v in variants)])}
    agents = list(config["agents"])
    rows.sort(key=lambda row: (order[row["switch"]], row["env"], agents.index(row["agent"])))
    return pd.DataFrame(rows, columns=list(LEDGER_COLUMNS))


def _paired_to_mean(chosen: Mapping[str, float], baseline: Mapping[int, Mapping[str, float]]) -> dict[str, float]:
    """Δ of one chosen run against the default's mean over seeds (no interval: one value)."""
    columns: dict[str, float] = {}
    for metric in ("sr", "spl"):
        delta = chosen[metric] - float(np.mean([values[metric] for values in baseline.values()]))
        columns |= {f"delta_{metric}_mean": delta, f"delta_{metric}_low": math.nan, f"delta_{metric}_high": math.nan}
    return columns


def ledger_latex(table: pd.DataFrame) -> str:
    """The ledger as a LaTeX table: per switch and agent, SR and SPL [95% CI] and their Δ from the default."""
    lines = [
        r"\begin{tabular}{llrrrr}",
        r"\toprule",
        r"\textbf{Switch flipped} & \textbf{Agent} & \textbf{SR} & $\Delta$\textbf{SR} & \textbf{SPL} & "
        r"$\Delta$\textbf{SPL} \\",
        r"\midrule",
    ]
    previous = None
    for row in table.to_dict("records"):
        label = "default" if row["switch"] == "(default)" else f"{row['switch']} = {row['value']}"
        if previous is not None and label != previous:
            lines.append(r"\midrule")
        cells = [
            _latex(label) if label != previous else "",
            f"{AGENT_LABELS.get(row['agent'], row['agent'])} ({row['env']})",
            format_interval(row["sr_mean"], row["sr_low"], row["sr_high"], 2),
            format_interval(row["delta_sr_mean"], row["delta_sr_low"], row["delta_sr_high"], 2),
            format_interval(row["spl_mean"], row["spl_low"], row["spl_high"], 3),
            format_interval(row["delta_spl_mean"], row["delta_spl_low"], row["delta_spl_high"], 3),
        ]
        lines.append(" & ".join(cells) + r" \\")
        previous = label
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def _latex(text: str) -> str:
    """Escape the characters of a switch name that LaTeX treats specially."""
    return text.replace("_", r"\_")
