"""The seed study as a figure: every training seed's test SR and SPL, their mean and its 95% interval.

One panel per metric; along x, one slot per env × agent (environments left to right, agents in the
paper's order within each). Each training seed of the selected configuration is a dot (spread
sideways in seed order, so equal values stay visible), the mean over seeds a bar across the slot
and its 95% Student t-interval (``qspirl.evaluation.stats.seed_summary``) a vertical line; one seed has no
interval; one row of panels per greedy protocol, the headline's first; the paper's single-run value
a cross where it reports the slot. The figure reads the
seed_summary rule's two tables as they are (the per-seed metrics, ``seed_metrics.parquet``, and the
summary, ``seed_summary.parquet``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..constants import AGENT_LABELS, AGENTS
from ..errors import ArtefactError
from ..evaluation.stats import of_seed_protocol
from .figures import AGENT_COLOURS

#: Metric column → axis label, in panel order.
SEED_STUDY_METRICS: dict[str, str] = {"sr": "success rate (SR)", "spl": "success-weighted path length (SPL)"}
#: Half the sideways spread of one slot's seed dots, and the half-width of its mean bar.
DOT_SPREAD = 0.18
MEAN_HALF_WIDTH = 0.3
#: Gap, in slots, between two environments' groups.
ENV_GAP = 0.8


def slots(summary: pd.DataFrame) -> list[tuple[int, str, float]]:
    """(env, agent, x) of every env × agent of ``summary``: envs ascending, agents in the paper's order."""

    def order(key: tuple[int, str]) -> tuple[int, int, str]:
        return key[0], AGENTS.index(key[1]) if key[1] in AGENTS else len(AGENTS), key[1]

    keys = sorted(
        {(int(env), str(agent)) for env, agent in zip(summary["env"], summary["agent"], strict=False)}, key=order
    )
    placed, x, previous = [], 0.0, None
    for env, agent in keys:
        if previous is not None:
            x += 1.0 + (ENV_GAP if env != previous else 0.0)
        placed.append((env, agent, x))
        previous = env
    return placed


def seed_offsets(count: int) -> np.ndarray:
    """Sideways offsets of ``count`` seed dots within a slot (0 for a single dot)."""
    return np.zeros(1) if count == 1 else np.linspace(-DOT_SPREAD, DOT_SPREAD, count)


def _check(frame: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [column for column in columns if column not in frame.columns]
    if missing:
        raise ArtefactError(f"the {what} lacks column(s) {missing}; rerun the seed_summary rule")


def seed_study_figure(
    per_seed: pd.DataFrame,
    summary: pd.DataFrame,
    protocols: Sequence[str] = ("unmasked",),
    paper: pd.DataFrame | None = None,
) -> Figure:
    """Dots per training seed, mean and 95% interval per env × agent, for SR and SPL: one row of
    panels per greedy protocol in ``protocols`` (see the module); with ``paper`` (the paper's table,
    ``paper_results.load_paper_results``), its value of each slot as a cross."""
    metrics = list(SEED_STUDY_METRICS)
    _check(per_seed, ["env", "agent", "train_seed", *metrics], "per-seed metrics table")
    _check(
        summary,
        ["env", "agent", "n_seeds", *(f"{m}_{part}" for m in metrics for part in ("mean", "low", "high"))],
        "seed summary",
    )
    rows = {
        protocol: (
            of_seed_protocol(per_seed, protocol, "per-seed metrics table"),
            of_seed_protocol(summary, protocol, "seed summary"),
        )
        for protocol in protocols
    }
    placed = slots(summary)
    width = max(4.5, 1.2 + 0.55 * len(placed)) * 2
    figure = Figure(figsize=(width, 3.8 * len(protocols)), layout="constrained")
    axes = figure.subplots(len(protocols), len(metrics), squeeze=False)
    for panels, (protocol, (seeds, means)) in zip(axes, rows.items(), strict=True):
        for ax, metric in zip(panels, metrics, strict=True):
            _draw_panel(ax, seeds, means.set_index(["env", "agent"]), placed, metric)
            if paper is not None:
                _draw_paper(ax, paper, placed, metric)
            ax.set_ylabel(f"{SEED_STUDY_METRICS[metric]}\n{protocol} greedy policy")
    axes[0][0].legend(fontsize=8, loc="lower left")
    seeds_text = ", ".join(str(n) for n in sorted({int(n) for n in summary["n_seeds"]}))
    figure.suptitle(
        f"Test SR and SPL over training seeds ({seeds_text} seeds per model; {', '.join(protocols)} greedy policy)",
        fontsize=10,
    )
    return figure


def _draw_panel(
    ax: Axes, per_seed: pd.DataFrame, indexed: pd.DataFrame, placed: list[tuple[int, str, float]], metric: str
) -> None:
    """One metric of one protocol: each slot's seed dots, its mean bar and its interval line."""
    for env, agent, x in placed:
        colour = AGENT_COLOURS.get(agent, "#444444")
        seeds = per_seed[(per_seed["env"] == env) & (per_seed["agent"] == agent)].sort_values("train_seed")
        values = seeds[metric].to_numpy(dtype=float)
        first = x == placed[0][2]
        if values.size:
            ax.plot(
                x + seed_offsets(values.size),
                values,
                linestyle="none",
                marker="o",
                markersize=4.5,
                color=colour,
                alpha=0.75,
                label="training seed" if first else None,
            )
        row = indexed.loc[(env, agent)]
        mean, low, high = (float(row[f"{metric}_{part}"]) for part in ("mean", "low", "high"))
        ax.hlines(
            mean,
            x - MEAN_HALF_WIDTH,
            x + MEAN_HALF_WIDTH,
            color="#111111",
            linewidth=1.6,
            label="mean over seeds" if first else None,
        )
        if np.isfinite(low) and np.isfinite(high):
            ax.vlines(x, low, high, color="#111111", linewidth=1.0, label="95% t-interval" if first else None)
    ax.set_xticks([x for _, _, x in placed], [AGENT_LABELS.get(agent, agent) for _, agent, _ in placed], fontsize=8)
    for env in dict.fromkeys(env for env, _, _ in placed):
        xs = [x for e, _, x in placed if e == env]
        ax.text(
            (xs[0] + xs[-1]) / 2,
            -0.16,
            f"{env}×{env}",
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="top",
            fontsize=9,
        )
    ax.set(ylim=(-0.03, 1.03), xlim=(-0.7, placed[-1][2] + 0.7))
    ax.grid(axis="y", alpha=0.3)


def _draw_paper(ax: Axes, paper: pd.DataFrame, placed: list[tuple[int, str, float]], metric: str) -> None:
    """The paper's value of each slot it reports, as a black cross (reference data, not ours)."""
    values = paper.set_index(["env", "agent"])[metric]
    points = [(x, float(values[(env, agent)])) for env, agent, x in placed if (env, agent) in values.index]
    if points:
        xs, ys = zip(*points, strict=True)
        ax.plot(xs, ys, linestyle="none", marker="x", markersize=6, color="#000000", label="the paper")
