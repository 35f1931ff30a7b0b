"""The environment's ``rgb_array`` frames, rasterised with numpy alone (a few milliseconds each).

Fast enough to record every step of an episode (``gymnasium.wrappers.RecordVideo``); the
trajectory figures (:mod:`qspirl.report.figures`) draw the same picture with matplotlib for the paper.
Cell (x, y) is a square of the frame with y pointing up: white free cells on light grid lines,
static obstacles dark, each dynamic obstacle's trace dashed red ending in a red square, the
agent's path solid blue, the start a green disc, the goal a gold disc and the agent a dark-blue
triangle along its heading (index h: h·45° counter-clockwise from +x).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

#: Side of a frame in pixels; the grid is centred in it with whole-pixel cells.
FRAME_PIXELS = 400
WHITE = (255, 255, 255)
GRID_COLOUR = (221, 221, 221)
OBSTACLE_COLOUR = (48, 48, 48)
PATH_COLOUR = (31, 95, 191)
DYNAMIC_COLOUR = (214, 39, 40)
AGENT_COLOUR = (11, 46, 107)
START_COLOUR = (44, 160, 44)
GOAL_COLOUR = (230, 168, 0)


class Grid(Protocol):
    """What a frame needs of :class:`qspirl.env.grid.EnvConfig`."""

    size: int
    start: tuple[int, int]
    goal: tuple[int, int]


class Canvas:
    """A frame's pixels and the map from cell coordinates (x, y), y up, to pixel centres."""

    def __init__(self, size: int) -> None:
        self.cell = max(1, FRAME_PIXELS // size)
        self.margin = (FRAME_PIXELS - self.cell * size) // 2
        self.size = size
        self.image = np.full((FRAME_PIXELS, FRAME_PIXELS, 3), WHITE, dtype=np.uint8)

    def centre(self, x: float, y: float) -> tuple[float, float]:
        """Pixel (row, column) of the centre of cell (x, y)."""
        return self.margin + (self.size - 0.5 - y) * self.cell, self.margin + (x + 0.5) * self.cell

    def fill_cell(self, x: int, y: int, colour: Sequence[int], inset: int = 0) -> None:
        """Paint cell (x, y), less ``inset`` pixels on each side."""
        if 0 <= x < self.size and 0 <= y < self.size:
            top, left = self.margin + (self.size - 1 - y) * self.cell, self.margin + x * self.cell
            self.image[top + inset : top + self.cell - inset, left + inset : left + self.cell - inset] = colour

    def grid_lines(self) -> None:
        """The light lines between cells."""
        ends = self.margin + self.cell * np.arange(self.size + 1)
        ends = np.minimum(ends, FRAME_PIXELS - 1)
        span = slice(self.margin, self.margin + self.cell * self.size)
        self.image[ends, span] = GRID_COLOUR
        self.image[span, ends] = GRID_COLOUR

    def window(self, x: int, y: int) -> tuple[slice, slice, np.ndarray, np.ndarray]:
        """The pixels of cell (x, y) and its neighbours: slices into the frame and their pixel centres."""
        row, col = self.centre(x, y)
        top, left = max(0, int(row - 1.5 * self.cell)), max(0, int(col - 1.5 * self.cell))
        bottom, right = (
            min(FRAME_PIXELS, int(row + 1.5 * self.cell) + 1),
            min(FRAME_PIXELS, int(col + 1.5 * self.cell) + 1),
        )
        rows, cols = np.ogrid[top:bottom, left:right]
        return slice(top, bottom), slice(left, right), rows + 0.5, cols + 0.5

    def polyline(self, cells: np.ndarray, colour: Sequence[int], width: int, dash: int = 0) -> None:
        """A line through the centres of ``cells`` (n, 2), ``width`` pixels wide; dashed every ``dash`` pixels."""
        if len(cells) < 2:
            return
        centres = np.array([self.centre(x, y) for x, y in cells])
        points = []
        for a, b in zip(centres[:-1], centres[1:], strict=True):
            count = int(np.abs(b - a).max()) + 1
            points.append(a + (b - a) * np.linspace(0.0, 1.0, count)[:, None])
        line = np.concatenate(points)
        if dash:
            line = line[(np.arange(len(line)) // dash) % 2 == 0]
        pixels = np.rint(line).astype(int)
        for dr in range(-(width // 2), width - width // 2):
            for dc in range(-(width // 2), width - width // 2):
                rows, cols = pixels[:, 0] + dr, pixels[:, 1] + dc
                keep = (rows >= 0) & (rows < FRAME_PIXELS) & (cols >= 0) & (cols < FRAME_PIXELS)
                self.image[rows[keep], cols[keep]] = colour

    def disc(self, x: int, y: int, radius: float, colour: Sequence[int]) -> None:
        """A filled disc of ``radius`` cells on cell (x, y)."""
        row, col = self.centre(x, y)
        down, across, rows, cols = self.window(x, y)
        self.image[down, across][(rows - row) ** 2 + (cols - col) ** 2 <= (radius * self.cell) ** 2] = colour

    def triangle(self, x: int, y: int, heading_index: int, colour: Sequence[int]) -> None:
        """An isosceles triangle on cell (x, y) pointing along the heading."""
        angle = heading_index * math.pi / 4
        forward = np.array([-math.sin(angle), math.cos(angle)])  # (row, column): y up is row down
        side = np.array([forward[1], -forward[0]])
        centre = np.array(self.centre(x, y))
        reach = 0.6 * self.cell
        corners = [centre + reach * forward, centre - 0.5 * reach * forward + 0.6 * reach * side]
        corners.append(centre - 0.5 * reach * forward - 0.6 * reach * side)
        down, across, rows, cols = self.window(x, y)
        sides = [
            (c1 - c0) * (rows - r0) - (r1 - r0) * (cols - c0)
            for (r0, c0), (r1, c1) in zip(corners, corners[1:] + corners[:1], strict=True)
        ]
        inside = np.logical_and.reduce([side <= 0 for side in sides]) | np.logical_and.reduce(
            [side >= 0 for side in sides]
        )
        self.image[down, across][inside] = colour


def _cells(value: Any) -> np.ndarray:
    """A sequence of (x, y) cells (lists, tuples or Parquet's nested arrays) as an int array (n, 2)."""
    return np.array([tuple(int(c) for c in cell) for cell in value], dtype=int).reshape(-1, 2)


def render_frame(env_config: Grid, episode: Mapping[str, Any], heading_index: int) -> np.ndarray:
    """The environment's current frame as a (400, 400, 3) uint8 array.

    ``episode`` holds ``static_obstacles``, ``dynamic_paths`` and ``agent_path`` (ending at the
    agent's cell), as an evaluation row or the environment's own record of the episode.
    """
    canvas = Canvas(env_config.size)
    canvas.grid_lines()
    for x, y in _cells(episode["static_obstacles"]):
        canvas.fill_cell(x, y, OBSTACLE_COLOUR)
    width = max(2, canvas.cell // 6)
    for trace in episode["dynamic_paths"]:
        cells = _cells(trace)
        canvas.polyline(cells, DYNAMIC_COLOUR, max(1, width // 2), dash=max(2, canvas.cell // 3))
        canvas.fill_cell(*cells[-1], DYNAMIC_COLOUR, inset=canvas.cell // 5)
    canvas.disc(*env_config.start, 0.35, START_COLOUR)
    canvas.disc(*env_config.goal, 0.45, GOAL_COLOUR)
    path = _cells(episode["agent_path"])
    canvas.polyline(path, PATH_COLOUR, width)
    canvas.triangle(*path[-1], heading_index, AGENT_COLOUR)
    return canvas.image
