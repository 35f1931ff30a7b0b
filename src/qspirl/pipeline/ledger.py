"""The reproduction ledger: what flipping each choice where the paper is silent changes.

Per env × agent, each variant's (:mod:`qspirl.pipeline.variants`) mean test SR and SPL over the training
seeds with a 95% t-interval, and their difference from the default runs, paired by training seed.
Every test-episode file holds both greedy protocols; every row reads the configured one
(``evaluate.mask_invalid``) but the ``evaluate.mask_invalid`` row, which reads the other protocol's
episodes of the default runs. The ``selection.unit: run`` variant reports the default runs' single
best one on validation, ``selection.split: test`` the single best one on the test seeds themselves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..constants import AGENT_LABELS, protocol_of
from ..evaluation import metrics
from ..evaluation.metrics import of_protocol
from ..evaluation.selection import select_candidate
from ..evaluation.stats import seed_interval
from ..report.latex import latex_escape
from ..report.tables import format_interval
from .variants import BASELINE, Variant, default_value, value_text

# fmt: off
#: What the paper says and what the authors' public training code does, for each switch
#: (docs/ledger.md; each switch's row in docs/choices.md).
CHOICES: dict[str, tuple[str, str]] = {
    "env.layout": ("randomized obstacles; no sampling procedure (§III-A)",
                   "per-coordinate rejection sampling from default_rng(seed), "
                   "then the diagonal, then dynamic obstacles"),
    "train.episode_seeds": ("silent", "episode k of every run on environment seed k"),
    "train.tau_schedule": ("Boltzmann with τ0 = 1, decay 0.999, τ_min = 0.05 (fixed-hyperparameter table); "
                           "the decay's unit not said",
                           "decayed per environment step"),
    "train.explore_valid_only": ("Boltzmann over the actions (§III-C)", "softmax over the valid actions only"),
    "train.tabular_lr": ("learning rate 0.005 (fixed-hyperparameter table)", "the same 0.005 as the TD step size"),
    "env.obstacle_distance": ("d°_{t-1} - d°_t (Eq. reward)", "both distances to the obstacles after their move"),
    "env.goal_step_penalty": ("+100 at the goal; -0.1 per step", "the goal step gets +100 without the -0.1"),
    "train.spike_replay": ("silent", "each visited state encoded once; the spike train is stored and replayed"),
    "hparams.neuron": ("LIF with τ_mem, τ_syn, Δt (hyperparameter table)",
                       "Norse LIFCell, integration step 1 ms whatever Δt"),
    "hparams.norse_reset": ("silent", "Norse LIFCell: the surrogate gradient flows through the reset"),
    "hparams.init": ("silent", "PyTorch's default initialisation"),
    "hparams.readout": ("the last spiking layer's outputs mean-pooled over time (§III-B)",
                        "the maximum over T of the last spiking layer's spikes"),
    "hparams.scaling_init": ("silent", "TorchLayer's default: scaling and weights uniform in [0, 2π)"),
    "qtable.encoding_draws": ("one Poisson realisation per state (§III-D)",
                              "the mean over 10 Poisson encodings per state (load_from_model)"),
    "evaluate.mask_invalid": ("π(s) = argmax over all five actions (§III-D)",
                              "argmax over all five (run_episode_qtable)"),
    "selection.unit": ("one run per configuration (§III-C)", "one run per configuration"),
    "selection.split": ("no validation set named (§III-C)", "no selection code published"),
}
# fmt: on
#: Columns of the ledger table, in order.
LEDGER_COLUMNS: tuple[str, ...] = (
    "switch",
    "value",
    "default",
    "paper",
    "authors",
    "env",
    "agent",
    "n_seeds",
    "sr_mean",
    "sr_low",
    "sr_high",
    "spl_mean",
    "spl_low",
    "spl_high",
    "delta_sr_mean",
    "delta_sr_low",
    "delta_sr_high",
    "delta_spl_mean",
    "delta_spl_low",
    "delta_spl_high",
)


# ----------------------------------------------------------------------------------------------

Episodes = Mapping[tuple[str, int, str, int], pd.DataFrame]


def _per_seed(frames: Mapping[int, pd.DataFrame], protocol: str) -> dict[int, dict[str, float]]:
    """Training seed → SR and SPL of its test episodes under ``protocol``."""
    return {
        seed: {key: metrics.summarize(of_protocol(frame, protocol))[key] for key in ("sr", "spl")}
        for seed, frame in frames.items()
    }


def _interval_columns(prefix: str, values: Sequence[float]) -> dict[str, float]:
    """``{prefix}_mean/_low/_high`` of values across training seeds (t-interval)."""
    mean, low, high = seed_interval(values)
    return {f"{prefix}_mean": mean, f"{prefix}_low": low, f"{prefix}_high": high}


def _row(
    switch: str,
    value: Any,
    default: Any,
    env: int,
    agent: str,
    variant: Mapping[int, Mapping[str, float]],
    baseline: Mapping[int, Mapping[str, float]],
) -> dict[str, Any]:
    """One ledger row: the variant's SR and SPL over its seeds and their difference from the default.

    Differences are paired by training seed (a seed the default lacks has no difference).
    """
    paper, authors = CHOICES.get(switch, ("", ""))
    row: dict[str, Any] = {
        "switch": switch,
        "value": value_text(value),
        "default": value_text(default),
        "paper": paper,
        "authors": authors,
        "env": int(env),
        "agent": agent,
        "n_seeds": len(variant),
    }
    for metric in ("sr", "spl"):
        values = [variant[seed][metric] for seed in variant]
        row |= _interval_columns(metric, values)
        paired = [variant[seed][metric] - baseline[seed][metric] for seed in variant if seed in baseline]
        row |= _interval_columns(f"delta_{metric}", paired)
    return row


def best_seed(episodes: Mapping[int, pd.DataFrame], threshold: float, protocol: str) -> int:
    """The training seed whose run the selection rule prefers on its own episodes under ``protocol``."""
    summaries = {f"seed{seed:06d}": metrics.summarize(of_protocol(frame, protocol)) for seed, frame in episodes.items()}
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
    ``selection.unit`` variant picks among them; ``selection.split`` among the default runs' test ones).
    """
    protocol = protocol_of(bool(config["evaluate"]["mask_invalid"]))
    threshold = config["selection"]["threshold"]
    rows = []
    for env in (int(e) for e in config["envs"]):
        for agent in config["agents"]:
            base_frames = {
                seed: test[(BASELINE, env, agent, seed)]
                for (name, e, a, seed) in test
                if (name, e, a) == (BASELINE, env, agent)
            }
            if not base_frames:
                continue
            baseline = _per_seed(base_frames, protocol)
            rows.append(_row("(default)", "", "", env, agent, baseline, {}))
            for variant in variants:
                if agent not in variant.agents:
                    continue
                default = default_value(config, variant)
                if variant.section == "selection":
                    pool = (
                        base_frames
                        if variant.switch == "selection.split"
                        else {seed: validation[(env, agent, seed)] for seed in base_frames}
                    )
                    seed = best_seed(pool, threshold, protocol)
                    chosen = {seed: baseline[seed]}
                    rows.append(_row(variant.switch, variant.value, default, env, agent, chosen, {}))
                    rows[-1] |= _paired_to_mean(chosen[seed], baseline)
                    continue
                if variant.section == "evaluate":
                    other = protocol_of(bool(variant.value))
                    rows.append(
                        _row(
                            variant.switch, variant.value, default, env, agent, _per_seed(base_frames, other), baseline
                        )
                    )
                    continue
                frames = {seed: test[(variant.name, env, agent, seed)] for seed in base_frames}
                rows.append(
                    _row(variant.switch, variant.value, default, env, agent, _per_seed(frames, protocol), baseline)
                )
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
            latex_escape(label) if label != previous else "",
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
