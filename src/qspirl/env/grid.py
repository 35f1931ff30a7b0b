"""The grid world of the paper (paper §III-A): a g×g grid with static and dynamic obstacles.

The agent keeps a heading that is always a multiple of 45°, stored as an integer index so the
heading→step map is exact. The hot path (``step``) is plain Python over small tuples: numpy per
call costs more than the arithmetic here, and training must never wait for the environment.

Two layout samplers exist (``EnvConfig.layout``, :mod:`qspirl.env.layout`): ``"paper"``, the authors'
procedure (rejection sampling of cells, then the training-only diagonal obstacle, then the dynamic
obstacles), and ``"uniform"``, which picks the static obstacles uniformly among the free cells.
Two reward details of the authors' environment are switches too (``obstacle_distance``,
``goal_step_penalty``). The actions are those of :mod:`qspirl.constants`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from ..constants import ACTION_TURNS, FORWARD_ACTION, NUM_ACTIONS
from ..errors import ConfigError, reject_unknown_keys
from . import state as state_codec
from .frames import render_frame
from .layout import LAYOUT_SAMPLERS, LAYOUTS

#: Static and dynamic obstacle counts per grid size (paper §III-A).
OBSTACLE_COUNTS: dict[int, tuple[int, int]] = {20: (6, 1), 30: (9, 1), 40: (12, 3)}
#: How an episode can end.
OUTCOMES: tuple[str, ...] = ("goal", "static", "dynamic", "out_of_bounds", "timeout")
# fmt: off
#: Heading index h (angle h·45°, counter-clockwise from +x) → cell offset (dx, dy).
MOVE_OFFSETS: tuple[tuple[int, int], ...] = (
    (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
)
# fmt: on
#: Dynamic-obstacle directions, indexed by D_o − 1: +y, +x, −y, −x.
DYNAMIC_DIRECTIONS: tuple[tuple[int, int], ...] = ((0, 1), (1, 0), (0, -1), (-1, 0))
#: Which obstacle positions d°_{t−1} is measured against (``EnvConfig.obstacle_distance``).
OBSTACLE_DISTANCES: tuple[str, ...] = ("after_move", "before_move")
#: Metres per cell in the authors' code: a 24.6 m diagonal over 28 cells (paper reports PL in m).
CELL_SIZE_M: float = 24.6 / (28 * math.sqrt(2))

_SECTOR = math.pi / 4
_HALF_SECTOR = math.pi / 8
_TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class EnvConfig:
    """Every constant of the environment (paper §III-A).

    Defaults are the paper's and, where it is silent, the authors' code's.

    ``layout`` picks the obstacle sampler (:data:`LAYOUTS`). ``obstacle_distance="after_move"``
    measures d°_{t−1} of the reward's exp term from the previous cell to the obstacles after this
    step's dynamic-obstacle move (authors); ``"before_move"`` reuses the previous observation's
    value. ``goal_step_penalty=False`` leaves −step_penalty off the step reaching the goal
    (authors). ``cell_size_m`` is the length of one cell in metres, for path lengths in m.
    """

    size: int = 20
    n_static: int | None = None
    n_dynamic: int | None = None
    start: tuple[int, int] = (1, 1)
    goal: tuple[int, int] | None = None
    max_steps: int = 300
    sensor_radius: float = 5.0
    diagonal_prob: float = 0.9
    beta1: float = 1.0
    beta2: float = -0.5
    beta3: float = 0.3
    step_penalty: float = 0.1
    goal_reward: float = 100.0
    collision_reward: float = -100.0
    timeout_penalty: float = -100.0
    dynamic_period: int = 2
    layout: str = "paper"
    obstacle_distance: str = "after_move"
    goal_step_penalty: bool = False
    cell_size_m: float = CELL_SIZE_M

    def __post_init__(self) -> None:
        for name in ("size", "max_steps", "dynamic_period", "n_static", "n_dynamic"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int | np.integer)):
                raise ConfigError(f"env.{name}={value!r} must be an integer, e.g. {name}=20, not a string or float")
            if value is not None:
                object.__setattr__(self, name, int(value))  # a numpy integer (a table's column) as a plain int
        if self.size < 4:
            raise ConfigError(f"env.size={self.size} is too small; use at least 4 (the paper: 20, 30, 40)")
        counts = OBSTACLE_COUNTS.get(self.size)
        if counts is None and (self.n_static is None or self.n_dynamic is None):
            raise ConfigError(
                f"env.size={self.size} has no default obstacle counts; set env.n_static and env.n_dynamic "
                f"(defaults exist for sizes {sorted(OBSTACLE_COUNTS)})"
            )
        if self.n_static is None:
            object.__setattr__(self, "n_static", counts[0])
        if self.n_dynamic is None:
            object.__setattr__(self, "n_dynamic", counts[1])
        if self.goal is None:
            object.__setattr__(self, "goal", (self.size - 1, self.size - 1))
        object.__setattr__(self, "start", tuple(self.start))
        object.__setattr__(self, "goal", tuple(self.goal))
        self._validate()

    def _validate(self) -> None:
        """Reject values no episode can be built from."""
        for name in ("start", "goal"):
            x, y = getattr(self, name)
            if not (0 <= x < self.size and 0 <= y < self.size):
                raise ConfigError(f"env.{name}={(x, y)} lies outside the {self.size}×{self.size} grid")
        if self.start == self.goal:
            raise ConfigError("env.start and env.goal are the same cell; choose two different cells")
        if self.n_static < 0 or self.n_dynamic < 0:
            raise ConfigError("env.n_static and env.n_dynamic must be ≥ 0")
        if self.n_static + self.n_dynamic + 3 > self.size * self.size:
            raise ConfigError(f"{self.n_static + self.n_dynamic} obstacles do not fit a {self.size}² grid")
        for name in ("max_steps", "dynamic_period"):
            if getattr(self, name) < 1:
                raise ConfigError(f"env.{name}={getattr(self, name)} must be ≥ 1")
        if not 0.0 <= self.diagonal_prob <= 1.0:
            raise ConfigError(f"env.diagonal_prob={self.diagonal_prob} must lie in [0, 1]")
        for name, choices in (("layout", LAYOUTS), ("obstacle_distance", OBSTACLE_DISTANCES)):
            if getattr(self, name) not in choices:
                raise ConfigError(f"env.{name}={getattr(self, name)!r} is unknown; choose one of {list(choices)}")
        if not isinstance(self.goal_step_penalty, bool):
            raise ConfigError(f"env.goal_step_penalty={self.goal_step_penalty!r} must be true or false")
        size_ok = isinstance(self.cell_size_m, (int, float)) and not isinstance(self.cell_size_m, bool)
        if not (size_ok and 0 < self.cell_size_m < math.inf):
            raise ConfigError(f"env.cell_size_m={self.cell_size_m!r} must be a positive number of metres")

    @classmethod
    def for_size(cls, size: int, **overrides: Any) -> EnvConfig:
        """The default environment of side ``size`` with any constants overridden."""
        return cls(size=size, **overrides)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> EnvConfig:
        """Build from a config mapping, naming any unknown key."""
        reject_unknown_keys("env", values, {f.name for f in fields(cls)})
        values = dict(values)
        for name in ("start", "goal"):
            if values.get(name) is not None:
                values[name] = tuple(values[name])
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of every resolved constant (JSON-friendly)."""
        data = asdict(self)
        data["start"], data["goal"] = list(self.start), list(self.goal)
        return data

    def with_(self, **changes: Any) -> EnvConfig:
        """A copy with some constants changed."""
        return replace(self, **changes)


def check_action(action: Any) -> int:
    """``action`` as an int, or a ConfigError naming it unless it is an integer in 0..4."""
    value = action.item() if isinstance(action, np.ndarray) and action.shape == () else action
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= value < NUM_ACTIONS:
        raise ConfigError(f"action {action!r} is not one of the actions 0..{NUM_ACTIONS - 1} (an integer)")
    return int(value)


def sector_code(dx: float, dy: float, heading_index: int) -> int:
    """Direction of (dx, dy) relative to the heading in 45° sectors: ahead 3, then CCW 2, 1, 8, 7, 6, 5, 4.

    The zero vector gives 1 (paper §III-A).
    """
    if dx == 0 and dy == 0:
        return 1
    relative = (math.atan2(dy, dx) - heading_index * _SECTOR + math.pi) % _TWO_PI - math.pi
    k = int((relative + _HALF_SECTOR) // _SECTOR) % 8
    return (2 - k) % 8 + 1


def angle_bin(ax: float, ay: float, bx: float, by: float) -> tuple[int, float]:
    """Bin 1..8 (width π/8) of the angle α ∈ [0, π] between vectors a and b, and sin α.

    A zero vector gives bin 1 and α = 0 (paper §III-A).
    """
    norm = math.hypot(ax, ay) * math.hypot(bx, by)
    if norm == 0.0:
        return 1, 0.0
    cosine = max(-1.0, min(1.0, (ax * bx + ay * by) / norm))
    alpha = math.acos(cosine)
    # Bins are half-open [kπ/8, (k+1)π/8); integer vectors can sit exactly on 45°, 90°, 135°, so a
    # tiny tolerance keeps those on the upper bin despite acos rounding.
    return min(int(alpha / _HALF_SECTOR + 1e-9), 7) + 1, math.sin(alpha)


class GridNavEnv(gym.Env):
    """Gymnasium environment: reset by seed (one seed, one layout), five relative-heading actions.

    Observations are (R_o, D_o, R_T, A); ``info["state_index"]`` is the canonical index of
    :mod:`qspirl.env.state` and ``info["action_mask"]`` (int8, shape (5,)) marks the actions whose next
    cell lies inside the grid, on every ``reset`` and ``step``: the valid-only exploration and the
    masked greedy policy of the paper (§III-C) choose among those. ``training=True`` adds the
    training-only diagonal obstacle (paper §III-A); ``config.layout`` picks the sampler and
    ``config.obstacle_distance`` / ``goal_step_penalty`` the reward details (see :class:`EnvConfig`).

    Importing :mod:`qspirl` registers it as ``qspirl/GridNav-v0``, so ``gymnasium.make`` builds it
    from the constants by name (``size=30, training=False, render_mode="rgb_array"``).
    ``render_mode="rgb_array"`` draws the layout, the agent with its heading and its path so far
    (kept by :meth:`step`, not by the training loop's :meth:`step_fast`) with numpy
    (:mod:`qspirl.env.frames`), fast enough for ``gymnasium.wrappers.RecordVideo``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 4}
    MOVE_OFFSETS = MOVE_OFFSETS
    FORWARD_ACTION = FORWARD_ACTION

    def __init__(
        self,
        config: EnvConfig | None = None,
        training: bool = False,
        render_mode: str | None = None,
        **constants: Any,
    ) -> None:
        """Build from ``config`` or, as ``gymnasium.make`` passes them, from :class:`EnvConfig`'s
        constants by name (``size`` defaults to 20); an unknown constant is named in the error."""
        super().__init__()
        if config is not None and constants:
            raise ConfigError(f"give either config or the constants {sorted(constants)}, not both")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode={render_mode!r} is unknown; choose one of {self.metadata['render_modes']}")
        self.config = config or EnvConfig.from_dict(constants)
        self.training = training
        self.render_mode = render_mode
        self.action_space = gym.spaces.Discrete(NUM_ACTIONS)
        self.observation_space = gym.spaces.MultiDiscrete(
            np.array(state_codec.COMPONENT_SIZES), start=np.array(state_codec.COMPONENT_LOWS)
        )
        self.static_obstacles: tuple[tuple[int, int], ...] = ()
        self.diagonal_obstacle: tuple[int, int] | None = None
        self.dynamic_positions: list[tuple[int, int]] = []
        self.dynamic_directions: list[int] = []
        self.agent_pos: tuple[int, int] = self.config.start
        self.heading_index = 0
        self.steps = 0
        self.outcome: str | None = None
        self.layout_seed: int | None = None
        self._static_set: frozenset[tuple[int, int]] = frozenset()
        self._state: tuple[int, int, int, int] = (1, 0, 1, 1)
        self._nearest_distance = 0.0
        self._nearest_static_sq = math.inf
        self._sin_alpha = 0.0
        self.state_index = 0
        self.agent_path: list[tuple[int, int]] = [self.agent_pos]
        self.dynamic_paths: list[list[tuple[int, int]]] = []

    # ----------------------------------------------------------------------------- layout
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Lay out the obstacles from ``seed`` (``config.layout``'s sampler) and put the agent on the
        start cell facing east.

        Gymnasium seeds ``np_random`` as ``numpy.random.default_rng(seed)`` would, so the layout of
        a seed is the same whether drawn here or by hand from ``default_rng(seed)``.
        """
        super().reset(seed=seed)
        self.layout_seed = seed
        layout = LAYOUT_SAMPLERS[self.config.layout](self.config, self.np_random, self.training)
        self.static_obstacles = tuple(layout.static)
        self._static_set = frozenset(layout.static)
        self.diagonal_obstacle = layout.diagonal
        self.dynamic_positions = layout.dynamic
        self.dynamic_directions = layout.directions
        self.agent_pos = self.config.start
        self.heading_index = 0
        self.steps = 0
        self.outcome = None
        self._start_trails()
        self._observe()
        return self._obs(), self._info()

    def reset_to_layout(
        self,
        static_obstacles: list[tuple[int, int]],
        dynamic_positions: list[tuple[int, int]] = (),
        dynamic_directions: list[int] = (),
        agent_pos: tuple[int, int] | None = None,
        heading_index: int = 0,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode on a hand-made layout (tests, figures, what-if scenarios).

        Dynamic directions are indices into :data:`DYNAMIC_DIRECTIONS` (0: +y, 1: +x, 2: −y, 3: −x).
        """
        if len(dynamic_positions) != len(dynamic_directions):
            raise ValueError("give one direction per dynamic obstacle")
        self.layout_seed = None
        self.static_obstacles = tuple(tuple(c) for c in static_obstacles)
        self._static_set = frozenset(self.static_obstacles)
        self.diagonal_obstacle = None
        self.dynamic_positions = [tuple(c) for c in dynamic_positions]
        self.dynamic_directions = list(dynamic_directions)
        self.agent_pos = tuple(agent_pos) if agent_pos is not None else self.config.start
        self.heading_index = heading_index % 8
        self.steps = 0
        self.outcome = None
        self._start_trails()
        self._observe()
        return self._obs(), self._info()

    # ----------------------------------------------------------------------------- dynamics
    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Turn, move one cell, move the dynamic obstacles, and score the step (paper §III-A, Eq. reward).

        ``action`` is an integer 0..4 (a Python or numpy integer, or a 0-d integer array).
        """
        reward, terminated, truncated = self.step_fast(check_action(action))
        self.agent_path.append(self.agent_pos)
        for trail, position in zip(self.dynamic_paths, self.dynamic_positions, strict=True):
            trail.append(position)
        return self._obs(), reward, terminated, truncated, self._info()

    def _start_trails(self) -> None:
        """The agent's path and the dynamic obstacles' traces begin at the episode's first cells."""
        self.agent_path = [self.agent_pos]
        self.dynamic_paths = [[position] for position in self.dynamic_positions]

    def step_fast(self, action: int) -> tuple[float, bool, bool]:
        """:meth:`step` without building the observation: (reward, terminated, truncated).

        With ``obstacle_distance="after_move"``, d°_{t−1} is recomputed from the previous cell only
        when a dynamic obstacle changed cell; otherwise the previous observation's value is the same.
        The dynamic obstacles move on every ``dynamic_period``-th step, but not on a step that
        collides or reaches the goal (the authors' code moves them before its goal check; this
        only matters for that last step's exp term, as the episode ends there).
        """
        if self.outcome is not None:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        if not 0 <= action < NUM_ACTIONS:
            raise ValueError(f"action {action} is outside 0..{NUM_ACTIONS - 1}")
        cfg = self.config
        previous_goal_distance = self._goal_distance()
        previous_obstacle_distance = self._nearest_distance
        px, py = self.agent_pos
        self.heading_index = (self.heading_index + ACTION_TURNS[action]) % 8
        dx, dy = MOVE_OFFSETS[self.heading_index]
        x, y = px + dx, py + dy
        self.steps += 1
        collision = self._collision_at(x, y)
        self.agent_pos = (x, y)
        if collision is not None:
            self.outcome = collision
            self._observe()
            return cfg.collision_reward, True, False
        if self.agent_pos == cfg.goal:
            self.outcome = "goal"
        elif self.steps % cfg.dynamic_period == 0:
            if self._move_dynamic_obstacles() and cfg.obstacle_distance == "after_move":
                previous_obstacle_distance = self._moved_distance_from(px, py)
        self._observe()
        reward = (
            cfg.beta1 * (previous_goal_distance - self._goal_distance())
            + math.exp(cfg.beta2 * (previous_obstacle_distance - self._nearest_distance))
            + cfg.beta3 * self._sin_alpha
        )
        if self.outcome == "goal":
            if cfg.goal_step_penalty:
                reward -= cfg.step_penalty
            return reward + cfg.goal_reward, True, False
        reward -= cfg.step_penalty
        if self.steps >= cfg.max_steps:
            self.outcome = "timeout"
            return reward + cfg.timeout_penalty, False, True
        return reward, False, False

    def _moved_distance_from(self, x: int, y: int) -> float:
        """Nearest-obstacle distance from the last observed cell (x, y), with the dynamic obstacles'
        current positions: the static part is the one :meth:`_observe` found there."""
        best = self._nearest_static_sq
        for qx, qy in self.dynamic_positions:
            d = (qx - x) ** 2 + (qy - y) ** 2
            if d < best:
                best = d
        return math.sqrt(best)

    def _collision_at(self, x: int, y: int) -> str | None:
        """What the agent would hit at (x, y): out_of_bounds, static, dynamic, or None."""
        g = self.config.size
        if not (0 <= x < g and 0 <= y < g):
            return "out_of_bounds"
        if (x, y) in self._static_set:
            return "static"
        if (x, y) in self.dynamic_positions:
            return "dynamic"
        return None

    def _move_dynamic_obstacles(self) -> bool:
        """Each dynamic obstacle moves one cell; if that cell is off-grid, static, another dynamic
        obstacle or the agent, it reverses direction and waits this tick (a choice where the paper is
        silent; docs/choices.md).

        Returns whether any obstacle changed cell.
        """
        g = self.config.size
        moved = False
        for i, (x, y) in enumerate(self.dynamic_positions):
            dx, dy = DYNAMIC_DIRECTIONS[self.dynamic_directions[i]]
            target = (x + dx, y + dy)
            blocked = (
                not (0 <= target[0] < g and 0 <= target[1] < g)
                or target in self._static_set
                or target in self.dynamic_positions
                or target == self.agent_pos
            )
            if blocked:
                self.dynamic_directions[i] = (self.dynamic_directions[i] + 2) % 4
            else:
                self.dynamic_positions[i] = target
                moved = True
        return moved

    # ----------------------------------------------------------------------------- observation
    def _goal_distance(self) -> float:
        gx, gy = self.config.goal
        return math.hypot(gx - self.agent_pos[0], gy - self.agent_pos[1])

    def _observe(self) -> None:
        """Compute the state tuple, the nearest-obstacle distance and sin α at the current position."""
        ax, ay = self.agent_pos
        best = math.inf
        ox = oy = 0
        nearest_dynamic = -1
        for sx, sy in self.static_obstacles:
            d = (sx - ax) ** 2 + (sy - ay) ** 2
            if d < best:
                best, ox, oy = d, sx, sy
        self._nearest_static_sq = best
        for i, (qx, qy) in enumerate(self.dynamic_positions):
            d = (qx - ax) ** 2 + (qy - ay) ** 2
            if d < best:
                best, ox, oy, nearest_dynamic = d, qx, qy, i
        if best == math.inf:
            self._nearest_distance = 0.0
            obstacle_sector, motion, bin_, self._sin_alpha = 1, 0, 1, 0.0
            gx, gy = self.config.goal
            goal_sector = sector_code(gx - ax, gy - ay, self.heading_index)
        else:
            self._nearest_distance = math.sqrt(best)
            ovx, ovy = ox - ax, oy - ay
            gx, gy = self.config.goal
            gvx, gvy = gx - ax, gy - ay
            obstacle_sector = sector_code(ovx, ovy, self.heading_index)
            goal_sector = sector_code(gvx, gvy, self.heading_index)
            motion = 0
            if nearest_dynamic >= 0 and self._nearest_distance <= self.config.sensor_radius:
                motion = self.dynamic_directions[nearest_dynamic] + 1
            bin_, self._sin_alpha = angle_bin(gvx, gvy, ovx, ovy)
        self._state = (obstacle_sector, motion, goal_sector, bin_)
        self.state_index = state_codec.to_index(self._state)

    @property
    def heading(self) -> float:
        """The heading θ in radians, wrapped to [−π, π)."""
        return (self.heading_index * _SECTOR + math.pi) % _TWO_PI - math.pi

    @property
    def state(self) -> state_codec.State:
        """The current discrete state (R_o, D_o, R_T, A)."""
        return state_codec.State(*self._state)

    def _obs(self) -> np.ndarray:
        return np.array(self._state, dtype=np.int64)

    def _info(self) -> dict[str, Any]:
        """The state index, the outcome so far, the step count and the valid actions as int8 (0/1)."""
        return {
            "state_index": self.state_index,
            "outcome": self.outcome,
            "steps": self.steps,
            "action_mask": np.array(self.valid_actions_list(), dtype=np.int8),
        }

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``, the current frame as a (400, 400, 3) uint8 array: obstacles,
        the dynamic traces, the path so far and the agent's heading (:func:`qspirl.env.frames.render_frame`)."""
        if self.render_mode is None:
            return None
        episode = {
            "static_obstacles": self.static_obstacles,
            "dynamic_paths": self.dynamic_paths,
            "agent_path": self.agent_path,
        }
        return render_frame(self.config, episode, self.heading_index)

    def valid_action_mask(self) -> np.ndarray:
        """Boolean mask of the actions whose next cell lies inside the grid (paper §III-C)."""
        return np.array(self.valid_actions_list(), dtype=bool)

    def valid_actions_list(self) -> list[bool]:
        """:meth:`valid_action_mask` as a list, for the training hot path."""
        g = self.config.size
        x, y = self.agent_pos
        mask = []
        for turn in ACTION_TURNS:
            dx, dy = MOVE_OFFSETS[(self.heading_index + turn) % 8]
            mask.append(0 <= x + dx < g and 0 <= y + dy < g)
        return mask
