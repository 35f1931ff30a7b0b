"""The noisy evaluation as a figure: SR and SPL exact, with shot noise and with device noise.

The noisy_eval rule (paper §IV-D, extended to every test seed) plays the selected Q-table three
ways: exact, with each state's circuit measured once on a noiseless simulator (shot noise alone)
and once on the configured backend (device noise plus shot noise). Per agent evaluated, this draws
each condition's SR and SPL with ± one standard error over the test episodes, and the share of
states whose greedy action changed against the exact table (none for the exact one). The frames are
the rule's summaries (``results/tables/noisy_eval_<backend>.parquet``), one per agent.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..constants import AGENT_LABELS
from ..errors import ArtefactError
from .noisy import NOISY_CONDITIONS, NOISY_LABELS

#: One colour per condition, in NOISY_CONDITIONS order.
CONDITION_COLOURS: dict[str, str] = {"exact": "#404040", "shot_noise": "#1f77b4", "device_noise": "#d62728"}
#: Columns of a summary the figure reads.
NOISY_FIGURE_COLUMNS: tuple[str, ...] = ("condition", "shots", "sr", "sr_se", "spl", "spl_se", "changed_actions")
#: Panels: column → axis label.
PANELS: dict[str, str] = {
    "sr": "success rate (SR)",
    "spl": "success-weighted path length (SPL)",
    "changed_actions": "greedy actions changed (share of states)",
}
#: Width of one condition's slot within an agent's group.
WIDTH = 0.26


def _ordered(summary: pd.DataFrame, agent: str) -> pd.DataFrame:
    """One agent's summary, its conditions in the rule's order; an unknown condition is an error."""
    missing = [column for column in NOISY_FIGURE_COLUMNS if column not in summary.columns]
    if missing:
        raise ArtefactError(f"the noisy-evaluation summary of {agent} lacks column(s) {missing}; rerun noisy_eval")
    unknown = sorted(set(summary["condition"]) - set(NOISY_CONDITIONS))
    if unknown:
        raise ArtefactError(f"the noisy-evaluation summary of {agent} has unknown condition(s) {unknown}")
    order = {condition: index for index, condition in enumerate(NOISY_CONDITIONS)}
    return summary.sort_values("condition", key=lambda column: column.map(order), ignore_index=True)


def condition_label(row: Mapping[str, object]) -> str:
    """'Shot noise (128 shots)': the condition's name, with its shots where a circuit ran."""
    label = NOISY_LABELS.get(str(row["condition"]), str(row["condition"]))
    shots = int(row["shots"]) if row["shots"] is not None and not pd.isna(row["shots"]) else 0
    return f"{label} ({shots} shots)" if shots else label


def noisy_eval_figure(summaries: Mapping[str, pd.DataFrame], backend: str) -> Figure:
    """SR, SPL (± SE) and changed greedy actions per condition, grouped by agent (see the module)."""
    frames = {agent: _ordered(summary, agent) for agent, summary in summaries.items()}
    if not frames:
        raise ArtefactError("the noisy-evaluation figure needs the summary of at least one agent")
    agents = list(frames)
    figure = Figure(figsize=(10.0, 3.6), layout="constrained")
    axes = figure.subplots(1, len(PANELS))
    labelled: set[str] = set()
    for group, agent in enumerate(agents):
        frame = frames[agent]
        offsets = (np.arange(len(frame)) - (len(frame) - 1) / 2) * WIDTH
        for offset, row in zip(offsets, frame.to_dict("records"), strict=True):
            condition = str(row["condition"])
            colour = CONDITION_COLOURS.get(condition, "#7f7f7f")
            label = condition_label(row) if condition not in labelled else None
            labelled.add(condition)
            x = group + offset
            for ax, column in zip(axes, PANELS, strict=True):
                value = float(row[column])
                if column == "changed_actions":
                    if condition != "exact":
                        ax.bar(x, value, width=WIDTH * 0.9, color=colour)
                    continue
                error = float(row[f"{column}_se"])
                ax.errorbar(
                    x,
                    value,
                    yerr=error if np.isfinite(error) else None,
                    fmt="o",
                    color=colour,
                    capsize=3,
                    markersize=5,
                    label=label if column == "sr" else None,
                )
    ticks = list(range(len(agents)))
    names = [AGENT_LABELS.get(agent, agent) for agent in agents]
    for ax, (column, ylabel) in zip(axes, PANELS.items(), strict=True):
        ax.set_xticks(ticks, names)
        ax.set_xlim(-0.6, len(agents) - 0.4)
        if column == "changed_actions":
            highest = max(float(frame[column].max()) for frame in frames.values())
            ax.set(ylabel=ylabel, ylim=(0.0, max(0.05, 1.15 * highest)))
        else:
            ax.set(ylabel=ylabel, ylim=(-0.03, 1.03))
        ax.grid(axis="y", alpha=0.3)
    figure.legend(loc="outside lower center", ncols=len(NOISY_CONDITIONS), fontsize=8, frameon=False)
    figure.suptitle(
        f"Noisy evaluation on {backend}: the Q-table exact, with shot noise and with device noise", fontsize=10
    )
    return figure
