"""The grid world: hand-checked dynamics, states, rewards and terminations, plus properties."""

import math
import time
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from qspirl import ENV_ID
from qspirl.env.grid import EnvConfig, GridNavEnv, angle_bin, sector_code
from qspirl.env.layout import LAYOUTS
from qspirl.errors import ConfigError

FORWARD = 2


def make_env(size=20, training=False, **overrides):
    return GridNavEnv(EnvConfig.for_size(size, **overrides), training=training)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_passes_gymnasium_env_checker_with_its_render_check(layout):
    env = gymnasium.make(ENV_ID, layout=layout, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a skipped render check or a missing render_fps would warn
        check_env(env.unwrapped)


def test_gymnasium_make_builds_the_grid_world_from_constants():
    env = gymnasium.make(ENV_ID, size=30, training=True, max_steps=50, layout="uniform")
    grid = env.unwrapped
    assert isinstance(grid, GridNavEnv) and grid.training and grid.render_mode is None
    assert grid.config == EnvConfig.for_size(30, max_steps=50, layout="uniform")
    env.reset(seed=2000)
    direct = make_env(30, training=True, max_steps=50, layout="uniform")
    direct.reset(seed=2000)
    assert grid.static_obstacles == direct.static_obstacles and grid.dynamic_positions == direct.dynamic_positions
    assert gymnasium.make(ENV_ID).unwrapped.config == EnvConfig()


def test_gymnasium_make_names_a_wrong_constant_or_render_mode():
    with pytest.raises(ConfigError, match="sensor_range"):
        gymnasium.make(ENV_ID, sensor_range=4)
    with pytest.raises(ConfigError, match=r"render_mode='human'.*\['rgb_array'\]"):
        GridNavEnv(render_mode="human")
    with pytest.raises(ConfigError, match="not both"):
        GridNavEnv(EnvConfig(), size=30)


def test_rendered_frames_show_the_episode_and_change_with_a_step():
    env = gymnasium.make(ENV_ID, size=20, render_mode="rgb_array")
    env.reset(seed=2000)
    first = env.render()
    assert first.shape == (400, 400, 3) and first.dtype == np.uint8
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 2
    env.step(FORWARD)
    second = env.render()
    assert second.shape == first.shape and (second != first).any()
    assert env.unwrapped.agent_path == [(1, 1), (2, 1)]
    assert [len(trail) for trail in env.unwrapped.dynamic_paths] == [2]


def test_step_keeps_the_path_and_render_without_a_mode_draws_nothing():
    env = make_env()
    env.reset_to_layout([], dynamic_positions=[(5, 5)], dynamic_directions=[1], agent_pos=(10, 10))
    env.step(FORWARD)
    env.step(4)
    assert env.agent_path == [(10, 10), (11, 10), (11, 11)]
    assert env.dynamic_paths == [[(5, 5), (5, 5), (6, 5)]]  # obstacles move on every second step
    assert env.render() is None
    env.reset(seed=3)
    assert env.agent_path == [(1, 1)] and [len(trail) for trail in env.dynamic_paths] == [1]


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("size,n_static,n_dynamic", [(20, 6, 1), (30, 9, 1), (40, 12, 3)])
def test_obstacle_counts_per_size(size, n_static, n_dynamic, layout):
    env = make_env(size, layout=layout)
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


def test_authors_defaults_and_their_switches():
    cfg = EnvConfig()
    assert (cfg.layout, cfg.obstacle_distance, cfg.goal_step_penalty) == ("paper", "after_move", False)
    assert cfg.cell_size_m == 24.6 / (28 * math.sqrt(2)) and cfg.cell_size_m == pytest.approx(0.6213, abs=1e-4)


@pytest.mark.parametrize(
    "key,value,match",
    [
        ("layout", "grid", r"env.layout='grid'.*\['paper', 'uniform'\]"),
        ("obstacle_distance", "now", r"\['after_move', 'before_move'\]"),
        ("goal_step_penalty", "yes", "true or false"),
        ("cell_size_m", 0.0, "positive"),
        ("cell_size_m", -1.0, "positive"),
        ("cell_size_m", math.inf, "positive"),
    ],
)
def test_new_env_choices_are_validated(key, value, match):
    with pytest.raises(ConfigError, match=match):
        EnvConfig.from_dict({"size": 20, key: value})


def test_config_round_trips_through_a_mapping():
    new = {"layout": "uniform", "obstacle_distance": "before_move", "goal_step_penalty": True, "cell_size_m": 1.5}
    cfg = EnvConfig.for_size(30, **new)
    data = cfg.to_dict()
    assert {k: data[k] for k in new} == new
    assert EnvConfig.from_dict(data) == cfg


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


@pytest.mark.parametrize("goal_step_penalty,penalty", [(False, 0.0), (True, 0.1)])
def test_goal_reward_by_hand(goal_step_penalty, penalty):
    env = make_env(goal_step_penalty=goal_step_penalty)
    env.reset_to_layout([(5, 5)], agent_pos=(18, 18), heading_index=1)
    _, reward, terminated, truncated, info = env.step(FORWARD)
    # the authors' env (False) leaves the −0.1 step penalty off the step that reaches the goal
    expected = math.sqrt(2) + math.exp(-0.5 * (13 * math.sqrt(2) - 14 * math.sqrt(2))) + 0.0 - penalty + 100
    assert reward == pytest.approx(expected)
    assert (terminated, truncated, info["outcome"]) == (True, False, "goal")


@pytest.mark.parametrize("goal_step_penalty", [False, True])
def test_steps_before_the_goal_keep_the_step_penalty(goal_step_penalty):
    env = make_env(goal_step_penalty=goal_step_penalty)
    env.reset_to_layout([(5, 5)], agent_pos=(17, 17), heading_index=1)
    _, reward, terminated, _, _ = env.step(FORWARD)  # (17,17) → (18,18); obstacle 12√2 → 13√2 away
    assert not terminated
    assert reward == pytest.approx(math.sqrt(2) + math.exp(-0.5 * -math.sqrt(2)) - 0.1)


def test_obstacle_distance_after_the_move_by_hand():
    """d°_{t−1} from the previous cell to the obstacles where they are after this step's move."""
    rewards = {}
    for mode in ("after_move", "before_move"):
        env = make_env(obstacle_distance=mode)
        env.reset_to_layout([(15, 15)], [(4, 3)], [3], agent_pos=(1, 2), heading_index=2)
        first = env.step(FORWARD)[1]  # (1,2) → (1,3); the obstacle waits (odd step)
        second = env.step(FORWARD)[1]  # (1,3) → (1,4); the obstacle moves −x: (4,3) → (3,3)
        assert env.dynamic_positions == [(3, 3)] and env.agent_pos == (1, 4)
        rewards[mode] = (first, second)
    assert rewards["after_move"][0] == rewards["before_move"][0]  # nothing moved on step 1
    progress = math.hypot(18, 16) - math.hypot(18, 15)
    sin_alpha = 48 / (math.hypot(18, 15) * math.sqrt(5))  # |(18,15) × (2,−1)| / (|a||b|)
    d_now = math.sqrt(5)  # (1,4) to (3,3)
    after = progress + math.exp(-0.5 * (2 - d_now)) + 0.3 * sin_alpha - 0.1  # (1,3) to (3,3): 2
    before = progress + math.exp(-0.5 * (3 - d_now)) + 0.3 * sin_alpha - 0.1  # (1,3) to (4,3): 3
    assert rewards["after_move"][1] == pytest.approx(after)
    assert rewards["before_move"][1] == pytest.approx(before)


def test_obstacle_distance_after_the_move_keeps_a_nearer_static_obstacle():
    rewards = []
    for mode in ("after_move", "before_move"):
        env = make_env(obstacle_distance=mode)
        env.reset_to_layout([(2, 3)], [(6, 3)], [3], agent_pos=(1, 2), heading_index=2)
        env.step(FORWARD)
        rewards.append(env.step(FORWARD)[1])  # the dynamic one moves to (5,3), still behind (2,3)
        assert env.dynamic_positions == [(5, 3)]
    assert rewards[0] == rewards[1]


def nearest(cell, obstacles):
    return min((math.dist(cell, o) for o in obstacles), default=0.0)


def lockstep_episode(seed):
    """Yield, per non-collision step of two 40×40 training envs that differ only in
    ``obstacle_distance``: the reward difference, the previous cell and the dynamic obstacles
    before the step, and the env after it."""
    after = GridNavEnv(EnvConfig.for_size(40, obstacle_distance="after_move"), training=True)
    before = GridNavEnv(EnvConfig.for_size(40, obstacle_distance="before_move"), training=True)
    after.reset(seed=seed)
    before.reset(seed=seed)
    rng = np.random.default_rng(seed)
    while after.outcome is None:
        action = int(rng.choice(np.flatnonzero(after.valid_action_mask())))
        previous, old_dynamic = after.agent_pos, list(after.dynamic_positions)
        difference = after.step_fast(action)[0] - before.step_fast(action)[0]
        if after.outcome not in {"static", "dynamic"}:
            yield difference, previous, old_dynamic, after


def test_obstacle_distance_modes_against_brute_force():
    """The two modes' rewards differ exactly by their exp terms, brute-forced over all obstacles."""
    moved_steps = 0
    for seed in range(20):
        for difference, previous, old_dynamic, env in lockstep_episode(seed):
            static, dynamic = env.static_obstacles, env.dynamic_positions
            d_now = nearest(env.agent_pos, [*static, *dynamic])
            d_after = nearest(previous, [*static, *dynamic])
            d_before = nearest(previous, [*static, *old_dynamic])
            moved_steps += old_dynamic != dynamic
            expected = math.exp(-0.5 * (d_after - d_now)) - math.exp(-0.5 * (d_before - d_now))
            assert difference == pytest.approx(expected, abs=1e-9)
    assert moved_steps >= 20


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


@pytest.mark.parametrize("layout", LAYOUTS)
def test_training_only_diagonal_obstacle(layout):
    seeds_with_diagonal = 0
    for seed in range(40):
        train_env, test_env = make_env(training=True, layout=layout), make_env(training=False, layout=layout)
        train_env.reset(seed=seed)
        test_env.reset(seed=seed)
        assert test_env.diagonal_obstacle is None
        diagonal = train_env.diagonal_obstacle
        if diagonal is not None:
            seeds_with_diagonal += 1
            x, y = diagonal
            assert x == y and 2 <= x <= 18
            assert train_env.static_obstacles == (*test_env.static_obstacles, diagonal)
        else:
            assert train_env.static_obstacles == test_env.static_obstacles
        if diagonal not in test_env.dynamic_positions:
            assert train_env.dynamic_positions == test_env.dynamic_positions
            assert train_env.dynamic_directions == test_env.dynamic_directions
    assert 28 <= seeds_with_diagonal <= 40  # placed with probability 0.9 when the cell is free


def test_valid_action_mask_at_a_corner():
    env = make_env()
    env.reset_to_layout([], agent_pos=(0, 0), heading_index=0)
    # east-facing at the origin: −90° (south) and −45° (south-east) leave the grid
    assert env.valid_action_mask().tolist() == [False, False, True, True, True]


@settings(max_examples=60, deadline=None)
@given(
    size=st.sampled_from([20, 30, 40]),
    seed=st.integers(0, 2**31 - 1),
    training=st.booleans(),
    layout=st.sampled_from(LAYOUTS),
    actions=st.lists(st.integers(0, 4), min_size=1, max_size=60),
)
def test_properties_of_random_episodes(size, seed, training, layout, actions):
    env = make_env(size, training=training, layout=layout)
    obs, _ = env.reset(seed=seed)
    cfg = env.config
    obstacles = set(env.static_obstacles) | set(env.dynamic_positions)
    assert cfg.start not in obstacles and cfg.goal not in obstacles
    assert len(obstacles) == len(env.static_obstacles) + len(env.dynamic_positions)
    assert len(env.static_obstacles) == cfg.n_static + (env.diagonal_obstacle is not None)
    assert len(env.dynamic_positions) == cfg.n_dynamic
    assert training or env.diagonal_obstacle is None
    sampled = (env.static_obstacles, list(env.dynamic_positions), list(env.dynamic_directions))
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
    again = make_env(size, training=training, layout=layout)
    replay = [again.reset(seed=seed)[0].tolist()]
    assert (again.static_obstacles, again.dynamic_positions, again.dynamic_directions) == sampled
    for action in actions[: len(trajectory) - 1]:
        replay.append(again.step(action)[0].tolist())
    assert replay == trajectory


# ----------------------------------------------------------------------------------------------
# What a Gymnasium user meets: the action mask, bad arguments, frames, video
# ----------------------------------------------------------------------------------------------


def test_info_carries_the_action_mask_on_reset_and_step():
    env = make_env()
    _, info = env.reset_to_layout([], agent_pos=(0, 0))  # facing east in the corner: −90°, −45° leave the grid
    assert info["action_mask"].dtype == np.int8 and info["action_mask"].shape == (5,)
    assert info["action_mask"].tolist() == [0, 0, 1, 1, 1]
    *_, info = env.step(4)  # +90°: north, to (0, 1)
    assert env.agent_pos == (0, 1) and env.heading_index == 2
    assert info["action_mask"].tolist() == [1, 1, 1, 0, 0]  # east, NE, north stay inside; NW and west leave
    _, info = env.reset(seed=2000)
    assert info["action_mask"].tolist() == env.valid_action_mask().astype(np.int8).tolist()


def test_a_masked_agent_never_leaves_the_grid():
    env = gymnasium.make(ENV_ID, size=20, max_steps=50)
    _, info = env.reset(seed=1)
    rng = np.random.default_rng(0)
    while True:
        action = rng.choice(np.flatnonzero(info["action_mask"]))
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert info["outcome"] != "out_of_bounds"


@pytest.mark.parametrize(
    ("constants", "message"),
    [
        ({"size": "20"}, r"env.size='20' must be an integer"),
        ({"size": 20.0}, r"env.size=20.0 must be an integer"),
        ({"max_steps": "300"}, r"env.max_steps='300' must be an integer"),
        ({"max_steps": 0}, r"env.max_steps=0 must be ≥ 1"),
        ({"size": 2}, r"env.size=2 is too small"),
    ],
)
def test_gymnasium_make_refuses_bad_constants_by_name(constants, message):
    with pytest.raises(ConfigError, match=message):
        gymnasium.make(ENV_ID, **constants)


def test_numpy_integer_constants_are_plain_ints():
    config = EnvConfig(size=np.int64(30), max_steps=np.int32(50))
    assert (config.size, config.max_steps) == (30, 50) and type(config.size) is int
    assert config == EnvConfig(size=30, max_steps=50)


@pytest.mark.parametrize("action", [2.7, 2.0, "2", 5, -1, True, np.array([2])])
def test_step_refuses_an_action_that_is_not_an_integer_in_range(action):
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"is not one of the actions 0\.\.4 \(an integer\)"):
        env.step(action)


@pytest.mark.parametrize("action", [2, np.int64(2), np.array(2)])
def test_step_takes_python_and_numpy_integers(action):
    env = make_env()
    env.reset_to_layout([], agent_pos=(5, 5))
    env.step(action)
    assert env.agent_pos == (6, 5)


def test_a_frame_shows_the_layout_path_and_heading_in_a_few_milliseconds():
    env = make_env()
    env.render_mode = "rgb_array"
    env.reset_to_layout([(5, 9)], dynamic_positions=[(15, 15)], dynamic_directions=[1], agent_pos=(10, 10))
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    assert (frame[(19 - 9) * 20 + 10, 5 * 20 + 10] == (48, 48, 48)).all()  # cell (5, 9): dark; y points up
    _, cols = np.nonzero((frame == (11, 46, 107)).all(axis=-1))  # the agent's triangle, on cell (10, 10)
    assert cols.max() - 210 > 210 - cols.min()  # its tip reaches further east than its base west
    env.heading_index = 4
    turned = env.render()
    assert (turned != frame).any()
    env.step(FORWARD)
    assert (env.render() != turned).any()  # the path grew
    started = time.perf_counter()
    for _ in range(20):
        env.render()
    assert (time.perf_counter() - started) / 20 < 0.05  # a few ms here; matplotlib took 0.75 s


def test_record_video_writes_a_non_empty_video_of_an_episode(tmp_path):
    pytest.importorskip("moviepy", reason="RecordVideo needs moviepy: pip install 'qspirl[video]'")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gymnasium.make(ENV_ID, size=20, render_mode="rgb_array", max_steps=10), str(tmp_path / "v"))
    env.reset(seed=2000)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(FORWARD)
        done = terminated or truncated
    env.close()
    videos = list((tmp_path / "v").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
