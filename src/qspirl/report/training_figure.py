"""Training curves with the exploration temperature: :func:`qspirl.report.figures.training_curves_figure`
plus each agent's Boltzmann temperature on a second axis of its success-rate panel.

A module of its own beside :mod:`qspirl.report.figures`, so that the rules drawing the trajectories
and the training curves rerun only for their own figure's code (:mod:`qspirl.pipeline.provenance`).

The temperature is the training log's ``temperature`` (``train_log.parquet``: the temperature at
an episode's first step, max(T_min, T_0·λ^t) with t the run's step or episode as
``train.tau_schedule`` says, paper §III-C); a log without it draws none.
"""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..constants import AGENT_LABELS
from .figures import AGENT_COLOURS, training_curves_figure

#: The legend's entry for every dashed temperature line.
TEMPERATURE_LABEL = "temperature (dashed, right axis)"


def training_figure(logs: Mapping[str, pd.DataFrame], window: int, env: int) -> Figure:
    """The training curves of ``logs`` with each agent's temperature per episode, dashed, on a twin axis."""
    figure = training_curves_figure(logs, window, env)
    success_ax = figure.axes[0]
    temperature_ax = success_ax.twinx()
    for agent, log in logs.items():
        if "temperature" in log.columns:
            label = f"{AGENT_LABELS.get(agent, agent)} temperature"
            temperature_ax.plot(
                log["episode"].to_numpy(),
                log["temperature"].astype(float),
                color=AGENT_COLOURS.get(agent),
                linestyle="--",
                linewidth=0.9,
                alpha=0.8,
                label=label,
            )
    temperature_ax.set_ylabel("temperature $T$ at episode start")
    temperature_ax.set_ylim(bottom=0.0)
    # One legend for the figure, below it, so that the twin axis draws over no legend.
    handles, labels = success_ax.get_legend_handles_labels()
    if success_ax.get_legend() is not None:
        success_ax.get_legend().remove()
    if temperature_ax.get_lines():
        handles.append(Line2D([], [], color="#555555", linestyle="--", linewidth=0.9))
        labels.append(TEMPERATURE_LABEL)
    figure.set_figheight(figure.get_figheight() + 0.3)
    figure.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8, frameon=False)
    return figure
