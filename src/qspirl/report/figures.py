"""The paper's figures (the paper's tables and figures): test trajectories per environment and training curves.

Figures are built on :class:`matplotlib.figure.Figure` directly, never through ``pyplot``, so no
GUI backend is touched and nothing global changes; saving goes through the Agg/PDF canvases.
Trajectories draw cell (x, y) centred on (x, y): static obstacles as dark cells, each dynamic
obstacle's motion as a dashed trace ending in a square, the agent's path as a solid line, the start
as a circle and the goal as a star. Saved PDFs carry no creation date, so a rerun gives equal files.
The environment's ``render_mode="rgb_array"`` frames show the same picture, rasterised with numpy
for speed (:mod:`qspirl.env.frames`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..artefacts import write_atomic
from ..constants import AGENT_LABELS
from ..env.grid import EnvConfig

#: One colour per agent, the same in every figure.
AGENT_COLOURS: dict[str, str] = {
    "qtable": "#7f7f7f",
    "mlp": "#1f77b4",
    "snn": "#2ca02c",
    "qmlp": "#ff7f0e",
    "qsnn": "#d62728",
}
OBSTACLE_COLOURS = ListedColormap(["#ffffff", "#303030"])
PATH_COLOUR = "#1f5fbf"
DYNAMIC_COLOUR = "#d62728"


def _cells(value: Any) -> np.ndarray:
    """A sequence of (x, y) cells (lists, tuples or Parquet's nested arrays) as an int array (n, 2)."""
    cells = [tuple(int(c) for c in cell) for cell in value]
    return np.array(cells, dtype=int).reshape(-1, 2)


def pick_episode(episodes: pd.DataFrame) -> pd.Series:
    """The episode a figure shows: the first successful one by seed, else the first one."""
    ordered = episodes.sort_values("seed")
    successful = ordered[ordered["success"].astype(bool)]
    return (successful if len(successful) else ordered).iloc[0]


def draw_trajectory(ax: Axes, env_config: EnvConfig, episode: Mapping[str, Any]) -> None:
    """One episode on its grid: obstacles, dynamic traces, the agent's path, start and goal."""
    draw_layout(ax, env_config, episode)
    ax.set_title(f"{env_config.size}×{env_config.size}, seed {int(episode['seed'])}: {episode['outcome']}", fontsize=9)


def draw_layout(ax: Axes, env_config: EnvConfig, episode: Mapping[str, Any]) -> None:
    """The grid, its static obstacles, each dynamic obstacle's trace, the agent's path, start and goal
    (``episode``'s ``static_obstacles``, ``dynamic_paths``, ``agent_path``): one figure panel."""
    size = env_config.size
    grid = np.zeros((size, size))
    for x, y in _cells(episode["static_obstacles"]):
        if 0 <= x < size and 0 <= y < size:
            grid[y, x] = 1
    extent = (-0.5, size - 0.5, -0.5, size - 0.5)
    ax.imshow(grid, cmap=OBSTACLE_COLOURS, vmin=0, vmax=1, origin="lower", extent=extent, interpolation="nearest")
    ax.set_xticks(np.arange(-0.5, size, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, size, 1), minor=True)
    ax.grid(which="minor", color="#dddddd", linewidth=0.3)
    ax.tick_params(which="minor", length=0)
    for index, trace in enumerate(episode["dynamic_paths"]):
        cells = _cells(trace)
        label = "dynamic obstacle" if index == 0 else None
        ax.plot(cells[:, 0], cells[:, 1], linestyle="--", color=DYNAMIC_COLOUR, linewidth=1.2, label=label)
        ax.plot(cells[-1, 0], cells[-1, 1], marker="s", color=DYNAMIC_COLOUR, markersize=5)
    path = _cells(episode["agent_path"])
    ax.plot(path[:, 0], path[:, 1], color=PATH_COLOUR, linewidth=1.8, label="agent")
    start, goal = env_config.start, env_config.goal
    ax.plot(*start, marker="o", color="#2ca02c", markersize=8, linestyle="none", label="start")
    ax.plot(*goal, marker="*", color="#e6a800", markersize=13, linestyle="none", label="goal")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlim(*extent[:2])
    ax.set_ylim(*extent[2:])
    ax.set_aspect("equal")


def trajectories_figure(panels: Sequence[tuple[EnvConfig, Mapping[str, Any]]], agent: str) -> Figure:
    """One agent's test episodes side by side, one panel per environment."""

    figure = Figure(figsize=(4.0 * len(panels), 4.3), layout="constrained")
    axes = figure.subplots(1, len(panels), squeeze=False)[0]
    for ax, (env_config, episode) in zip(axes, panels, strict=True):
        draw_trajectory(ax, env_config, episode)
    handles, labels = axes[0].get_legend_handles_labels()
    for ax in axes[1:]:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    figure.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8, frameon=False)
    figure.suptitle(f"{AGENT_LABELS.get(agent, agent)} test trajectories", fontsize=10)
    return figure


def training_curves_figure(logs: Mapping[str, pd.DataFrame], window: int, env: int) -> Figure:
    """Rolling success rate and return against episode, one line per agent (``train_log.parquet`` frames)."""

    figure = Figure(figsize=(9.0, 3.4), layout="constrained")
    success_ax, return_ax = figure.subplots(1, 2)
    for agent, log in logs.items():
        colour = AGENT_COLOURS.get(agent)
        label = AGENT_LABELS.get(agent, agent)
        episode = log["episode"].to_numpy()
        success = log["success"].astype(float).rolling(window, min_periods=1).mean()
        returns = log["return"].astype(float)
        success_ax.plot(episode, success, color=colour, label=label, linewidth=1.3)
        return_ax.plot(episode, returns, color=colour, alpha=0.2, linewidth=0.6)
        return_ax.plot(episode, returns.rolling(window, min_periods=1).mean(), color=colour, label=label, linewidth=1.3)
    success_ax.set(xlabel="episode", ylabel=f"success rate (rolling {window})", ylim=(-0.02, 1.02))
    return_ax.set(xlabel="episode", ylabel=f"return (raw, rolling {window})")
    for ax in (success_ax, return_ax):
        ax.grid(alpha=0.3)
    success_ax.legend(fontsize=8)
    figure.suptitle(f"Training curves, {env}×{env}", fontsize=10)
    return figure


def save_figure(figure: Figure, *paths: str | Path, dpi: int = 200) -> list[Path]:
    """Write ``figure`` to each path (format from the suffix: .pdf, .png, ...), atomically and reproducibly."""
    written = []
    for path in paths:
        path = Path(path)
        fmt = path.suffix.lstrip(".").lower()
        metadata = {"CreationDate": None} if fmt == "pdf" else {"Software": None} if fmt == "png" else None
        write_atomic(path, lambda tmp: figure.savefig(tmp, format=fmt, dpi=dpi, metadata=metadata))
        written.append(path)
    return written
