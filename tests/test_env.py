"""The grid world: hand-checked dynamics, states, rewards and terminations, plus properties."""

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from qspirl.env import (
    EnvConfig,
    GridNavEnv,
    angle_bin,
    sector_code,
)
from qspirl.errors import ConfigError

FORWARD = 2


def make_env(size=20, training=False, **overrides):
    return GridNavEnv(EnvConfig.for_size(size, **overrides), training=training)


def test_passes_gymnasium_env_checker():
    check_env(make_env(20), skip_render_check=True)


@pytest.mark.parametrize("size,n_static,n_dynamic", [(20, 6, 1), (30, 9, 1), (40, 12, 3)])
def test_obstacle_counts_per_size(size, n_static, n_dynamic):
    env = make_env(size)
    env.reset(seed=2000)
    assert len(env.static_obstacles) == n_static
    assert len(env.dynamic_positions) == n_dynamic
    assert env.config.start == (1, 1) and env.config.goal == (size - 1, size - 1)


def test_unknown_size_needs_counts():
    with pytest.raises(ConfigError, match="n_static and env.n_dynamic"):
        EnvConfig.for_size(25)
    assert EnvConfig.for_size(25, n_static=3, n_dynamic=0).n_static == 3


def test_unknown_env_key_is_named():
    with pytest.raises(ConfigError, match="sensor_range"):
        EnvConfig.from_dict({"size": 20, "sensor_range": 4})


# Hand-listed: heading index h is the angle h·45° counter-clockwise from +x.
HEADING_STEPS = {0: (1, 0), 1: (1, 1), 2: (0, 1), 3: (-1, 1), 4: (-1, 0), 5: (-1, -1), 6: (0, -1), 7: (1, -1)}


@pytest.mark.parametrize("heading", range(8))
def test_heading_to_step_for_all_eight_headings(heading):
    env = make_env()
    env.reset_to_layout([], agent_pos=(10, 10), heading_index=heading)
    env.step(FORWARD)
    dx, dy = HEADING_STEPS[heading]
    assert env.agent_pos == (10 + dx, 10 + dy)
    theta = heading * math.pi / 4
    assert (dx, dy) == (round(math.cos(theta)), round(math.sin(theta)))


@pytest.mark.parametrize(
    "action,heading_index,radians",
    [(0, 6, -math.pi / 2), (1, 7, -math.pi / 4), (2, 0, 0.0), (3, 1, math.pi / 4), (4, 2, math.pi / 2)],
)
def test_each_action_changes_heading(action, heading_index, radians):
    env = make_env()
    env.reset_to_layout([], agent_pos=(10, 10))
    env.step(action)
    assert env.heading_index == heading_index
    assert env.heading == pytest.approx(radians)


def test_heading_wraps_to_minus_pi():
    env = make_env()
    env.reset_to_layout([], agent_pos=(10, 10))
    env.step(4)
    env.step(4)
    assert env.heading == pytest.approx(-math.pi)
    assert env.agent_pos == (9, 11) and env.heading_index == 4


def test_reset_starts_at_start_facing_east():
    env = make_env()
    env.reset(seed=5)
    assert env.agent_pos == (1, 1) and env.heading == 0.0 and env.steps == 0


def test_ordinary_step_reward_by_hand():
    env = make_env()
    env.reset_to_layout([(5, 1)])
    _, reward, terminated, truncated, info = env.step(FORWARD)
    # agent (1,1) → (2,1); goal (19,19); obstacle (5,1)
    progress = math.hypot(18, 18) - math.hypot(17, 18)
    obstacle = math.exp(-0.5 * (4 - 3))
    sin_alpha = 18 / math.hypot(17, 18)  # angle between (17,18) and (3,0)
    assert reward == pytest.approx(1.0 * progress + obstacle + 0.3 * sin_alpha - 0.1)
    assert (terminated, truncated, info["outcome"]) == (False, False, None)


def test_goal_reward_by_hand():
    env = make_env()
    env.reset_to_layout([(5, 5)], agent_pos=(18, 18), heading_index=1)
    _, reward, terminated, truncated, info = env.step(FORWARD)
    expected = math.sqrt(2) + math.exp(-0.5 * (13 * math.sqrt(2) - 14 * math.sqrt(2))) + 0.0 - 0.1 + 100
    assert reward == pytest.approx(expected)
    assert (terminated, truncated, info["outcome"]) == (True, False, "goal")


@pytest.mark.parametrize(
    "layout,agent_pos,heading,outcome",
    [
        (dict(static_obstacles=[]), (0, 5), 4, "out_of_bounds"),
        (dict(static_obstacles=[(2, 1)]), (1, 1), 0, "static"),
        (dict(static_obstacles=[], dynamic_positions=[(2, 1)], dynamic_directions=[0]), (1, 1), 0, "dynamic"),
    ],
)
def test_collisions_end_with_minus_100(layout, agent_pos, heading, outcome):
    env = make_env()
    env.reset_to_layout(**layout, agent_pos=agent_pos, heading_index=heading)
    _, reward, terminated, truncated, info = env.step(FORWARD)
    assert (reward, terminated, truncated, info["outcome"]) == (-100.0, True, False, outcome)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(FORWARD)


def test_timeout_at_exactly_300_steps():
    env = make_env()
    env.reset_to_layout([(2, 2)], agent_pos=(10, 10))
    for step in range(1, 301):
        _, reward, terminated, truncated, info = env.step(4)  # a 4-cell square, forever
        assert not terminated
        if step < 300:
            assert not truncated and info["outcome"] is None
    assert truncated and info["outcome"] == "timeout" and env.steps == 300
    assert reward < -90  # the shaped reward plus the −100 timeout penalty


def test_timeout_penalty_is_added_to_the_shaped_reward():
    env = make_env(max_steps=1)
    env.reset_to_layout([(5, 1)])
    _, reward, _, truncated, _ = env.step(FORWARD)
    progress = math.hypot(18, 18) - math.hypot(17, 18)
    shaped = progress + math.exp(-0.5) + 0.3 * 18 / math.hypot(17, 18) - 0.1
    assert truncated and reward == pytest.approx(shaped - 100)


def walk_north(env, steps):
    """Move the agent up the x=1 column, away from everything, and record the dynamic obstacles."""
    positions = []
    for _ in range(steps):
        env.step(FORWARD)
        positions.append(list(env.dynamic_positions))
    return positions


def test_dynamic_obstacle_moves_every_second_step():
    env = make_env()
    env.reset_to_layout([], [(10, 5)], [1], agent_pos=(1, 2), heading_index=2)
    trace = walk_north(env, 4)
    assert trace == [[(10, 5)], [(11, 5)], [(11, 5)], [(12, 5)]]


def test_dynamic_obstacle_reverses_at_a_wall():
    env = make_env()
    env.reset_to_layout([], [(19, 5)], [1], agent_pos=(1, 2), heading_index=2)
    trace = walk_north(env, 4)
    assert trace == [[(19, 5)], [(19, 5)], [(19, 5)], [(18, 5)]]
    assert env.dynamic_directions == [3]


def test_dynamic_obstacle_reverses_at_a_static_obstacle():
    env = make_env()
    env.reset_to_layout([(12, 5)], [(11, 5)], [1], agent_pos=(1, 2), heading_index=2)
    trace = walk_north(env, 4)
    assert trace == [[(11, 5)], [(11, 5)], [(11, 5)], [(10, 5)]]


def test_dynamic_obstacles_reverse_at_each_other():
    env = make_env()
    env.reset_to_layout([], [(11, 5), (12, 5)], [1, 3], agent_pos=(1, 2), heading_index=2)
    trace = walk_north(env, 4)
    assert trace[1] == [(11, 5), (12, 5)]
    assert trace[3] == [(10, 5), (13, 5)]


def test_dynamic_obstacle_reverses_at_the_agent():
    env = make_env()
    env.reset_to_layout([], [(5, 3)], [3], agent_pos=(3, 3), heading_index=0)
    env.step(2)  # agent → (4, 3); obstacle waits (odd step)
    env.step(0)  # agent turns south → (4, 2); obstacle moves west onto (4, 3)
    assert env.dynamic_positions == [(4, 3)]
    env.reset_to_layout([], [(6, 3)], [3], agent_pos=(3, 3), heading_index=0)
    env.step(2)
    env.step(2)  # agent → (5, 3), right where the obstacle would go: it reverses instead
    assert env.dynamic_positions == [(6, 3)] and env.dynamic_directions == [1]
    assert env.outcome is None


@pytest.mark.parametrize(
    "vector,code",
    [
        ((10, 4), 3), ((10, 5), 2), ((1, 2), 2), ((1, 3), 1), ((0, 1), 1), ((-1, 3), 1),
        ((-1, 2), 8), ((-2, 1), 8), ((-3, 1), 7), ((-1, 0), 7), ((-3, -1), 7), ((-2, -1), 6),
        ((-1, -2), 6), ((-1, -3), 5), ((0, -1), 5), ((1, -3), 5), ((1, -2), 4), ((10, -5), 4),
        ((10, -4), 3), ((0, 0), 1),
    ],
)  # fmt: skip
def test_sector_boundaries_heading_east(vector, code):
    assert sector_code(*vector, heading_index=0) == code


def test_sectors_turn_with_the_heading():
    assert sector_code(0, 1, heading_index=2) == 3
    assert sector_code(1, 0, heading_index=2) == 5
    assert sector_code(-1, 0, heading_index=2) == 1
    assert sector_code(-1, -1, heading_index=1) == 7


@pytest.mark.parametrize(
    "a,b,bin_",
    [
        ((1, 0), (1, 0), 1), ((1, 0), (2, 1), 2), ((1, 0), (1, 1), 3), ((1, 0), (1, 2), 3),
        ((1, 0), (0, 1), 5), ((1, 0), (-1, 1), 7), ((1, 0), (-3, 1), 8), ((1, 0), (-1, 0), 8),
        ((0, 0), (1, 0), 1), ((1, 0), (0, 0), 1),
    ],
)  # fmt: skip
def test_angle_bins(a, b, bin_):
    assert angle_bin(*a, *b)[0] == bin_


def test_dynamic_motion_code_within_and_beyond_the_sensor_radius():
    env = make_env()
    obs, _ = env.reset_to_layout([(15, 15)], [(6, 1)], [0])  # distance exactly 5, moving +y
    assert obs[1] == 1
    obs, _ = env.reset_to_layout([(15, 15)], [(6, 2)], [1])  # distance √26 > 5
    assert obs[1] == 0
    obs, _ = env.reset_to_layout([(15, 15)], [(1, 3)], [3])  # moving −x, distance 2
    assert obs[1] == 4
    obs, _ = env.reset_to_layout([(2, 2)], [(1, 4)], [2])  # the static one is nearer
    assert obs[1] == 0


def test_state_of_a_hand_drawn_layout():
    env = make_env()
    obs, info = env.reset_to_layout([(1, 4)], [(10, 10)], [1])
    # obstacle straight north of an east-facing agent: sector 1; goal at 45°: sector 2;
    # angle between (18, 18) and (0, 3) is 45°: bin 3
    assert tuple(obs) == (1, 0, 2, 3)
    assert info["state_index"] == env.state_index


def test_training_only_diagonal_obstacle():
    seeds_with_diagonal = 0
    for seed in range(40):
        train_env, test_env = make_env(training=True), make_env(training=False)
        train_env.reset(seed=seed)
        test_env.reset(seed=seed)
        assert test_env.diagonal_obstacle is None
        diagonal = train_env.diagonal_obstacle
        if diagonal is not None:
            seeds_with_diagonal += 1
            x, y = diagonal
            assert x == y and 2 <= x <= 18
            assert set(train_env.static_obstacles) == set(test_env.static_obstacles) | {diagonal}
        else:
            assert train_env.static_obstacles == test_env.static_obstacles
        assert train_env.dynamic_positions == test_env.dynamic_positions
    assert 28 <= seeds_with_diagonal <= 40  # placed with probability 0.9 when the cell is free


def test_valid_action_mask_at_a_corner():
    env = make_env()
    env.reset_to_layout([], agent_pos=(0, 0), heading_index=0)
    # east-facing at the origin: −90° (south) and −45° (south-east) leave the grid
    assert env.valid_action_mask().tolist() == [False, False, True, True, True]


def test_layout_uses_default_rng_of_the_seed():
    env = make_env()
    env.reset(seed=1234)
    rng = np.random.default_rng(1234)
    free = [(x, y) for x in range(20) for y in range(20) if (x, y) not in {(1, 1), (19, 19)}]
    picks = rng.choice(len(free), size=6, replace=False)
    assert env.static_obstacles == tuple(free[i] for i in sorted(picks.tolist()))


@settings(max_examples=60, deadline=None)
@given(
    size=st.sampled_from([20, 30, 40]),
    seed=st.integers(0, 2**31 - 1),
    training=st.booleans(),
    actions=st.lists(st.integers(0, 4), min_size=1, max_size=60),
)
def test_properties_of_random_episodes(size, seed, training, actions):
    env = make_env(size, training=training)
    obs, _ = env.reset(seed=seed)
    cfg = env.config
    obstacles = set(env.static_obstacles) | set(env.dynamic_positions)
    assert cfg.start not in obstacles and cfg.goal not in obstacles
    assert len(obstacles) == len(env.static_obstacles) + len(env.dynamic_positions)
    layout = (env.static_obstacles, list(env.dynamic_positions), list(env.dynamic_directions))
    trajectory = [obs.tolist()]
    for action in actions:
        assert env.observation_space.contains(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        assert math.isfinite(reward)
        assert 0 <= info["state_index"] < 2560
        trajectory.append(obs.tolist())
        if terminated or truncated:
            assert info["outcome"] in {"goal", "static", "dynamic", "out_of_bounds", "timeout"}
            break
    assert env.observation_space.contains(obs)
    again = make_env(size, training=training)
    replay = [again.reset(seed=seed)[0].tolist()]
    assert (again.static_obstacles, again.dynamic_positions, again.dynamic_directions) == layout
    for action in actions[: len(trajectory) - 1]:
        replay.append(again.step(action)[0].tolist())
    assert replay == trajectory
