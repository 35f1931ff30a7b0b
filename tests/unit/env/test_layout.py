"""The obstacle layouts (paper §III-A): the authors' sampler followed draw by draw, and the uniform one."""

import numpy as np
import pytest

from qspirl.env.grid import EnvConfig, GridNavEnv
from qspirl.env.layout import paper_layout
from qspirl.errors import ConfigError


def make_env(training=False, **overrides):
    """The 20 × 20 grid world, whose reset draws the layout under test."""
    return GridNavEnv(EnvConfig.for_size(20, **overrides), training=training)


def test_paper_layout_of_seed_2000_by_hand():
    rng = np.random.default_rng(2000)
    static = []
    for _ in range(6):
        x = int(rng.integers(0, 20))
        y = int(rng.integers(0, 20))
        static.append((x, y))
    assert static == [(4, 11), (4, 13), (3, 0), (9, 10), (9, 12), (10, 5)]  # none rejected
    n = int(rng.integers(1, 18))
    assert n == 8  # diagonal cell (9, 9): free, so u is drawn
    assert rng.random() < 0.9
    x = int(rng.integers(0, 20))
    y = int(rng.integers(0, 20))
    assert (x, y) == (19, 3)
    assert rng.integers(0, 4, size=1).tolist() == [2]  # −y
    for training in (True, False):
        env = make_env(training=training)
        env.reset(seed=2000)
        diagonal = (9, 9) if training else None
        assert env.static_obstacles == tuple(static) + ((diagonal,) if training else ())
        assert env.diagonal_obstacle == diagonal
        assert (env.dynamic_positions, env.dynamic_directions) == ([(19, 3)], [2])


@pytest.mark.parametrize(
    "seed,training,static,diagonal,dynamic,directions",
    [
        (0, True, [(17, 12), (10, 5), (6, 0), (1, 0), (3, 16), (12, 18), (10, 10)], (10, 10), [(12, 12)], [2]),
        (0, False, [(17, 12), (10, 5), (6, 0), (1, 0), (3, 16), (12, 18)], None, [(12, 12)], [2]),
        # diagonal cell (11, 11) is a static obstacle: no u is drawn in either mode
        (24, True, [(7, 6), (15, 8), (15, 11), (2, 10), (8, 11), (11, 11)], None, [(17, 6)], [0]),
        (24, False, [(7, 6), (15, 8), (15, 11), (2, 10), (8, 11), (11, 11)], None, [(17, 6)], [0]),
        # the first dynamic draw is the diagonal cell (4, 4): rejected in training, kept in test
        (322, True, [(1, 6), (5, 9), (3, 5), (6, 5), (16, 11), (12, 3), (4, 4)], (4, 4), [(13, 1)], [3]),
        (322, False, [(1, 6), (5, 9), (3, 5), (6, 5), (16, 11), (12, 3)], None, [(4, 4)], [2]),
    ],
)  # fmt: skip
def test_paper_layouts_followed_by_hand(seed, training, static, diagonal, dynamic, directions):
    env = make_env(training=training)
    env.reset(seed=seed)
    assert env.static_obstacles == tuple(static) and env.diagonal_obstacle == diagonal
    assert (env.dynamic_positions, env.dynamic_directions) == (dynamic, directions)


def test_no_u_is_drawn_when_the_diagonal_cell_is_taken():
    """Seed 24: the diagonal cell (11, 11) is the 6th static obstacle, so the dynamic cell is the
    very next draw; drawing a u there would have given another dynamic obstacle."""
    rng, with_u = np.random.default_rng(24), np.random.default_rng(24)
    static = [(int(rng.integers(0, 20)), int(rng.integers(0, 20))) for _ in range(6)]
    n = int(rng.integers(1, 18))
    assert static[-1] == (1 + n, 1 + n) == (11, 11)
    for _ in range(13):  # the same 6 pairs and n, then a u
        with_u.integers(0, 20)
    with_u.random()
    drawn = (int(rng.integers(0, 20)), int(rng.integers(0, 20)))
    assert drawn == (17, 6) != (int(with_u.integers(0, 20)), int(with_u.integers(0, 20)))
    env = make_env(training=True)
    env.reset(seed=24)
    assert env.dynamic_positions == [drawn] and env.diagonal_obstacle is None


class ScriptedRng:
    """A stand-in generator that returns scripted numbers and records every call."""

    def __init__(self, integers, randoms=()):
        self.integers_left, self.randoms_left, self.calls = list(integers), list(randoms), []

    def integers(self, low, high=None, size=None):
        self.calls.append(("integers", low, high, size))
        if size is None:
            return np.int64(self.integers_left.pop(0))
        return np.array([self.integers_left.pop(0) for _ in range(size)])

    def random(self):
        self.calls.append(("random",))
        return self.randoms_left.pop(0)


def test_paper_sampler_rejects_start_goal_and_repeats_and_skips_u_on_a_taken_diagonal():
    cfg = EnvConfig.for_size(20, n_static=2, n_dynamic=1)
    # static: start, goal, (3,3), (3,3) again, (5,5); n = 4 → (5,5) is static; dynamic: (3,3), (6,6)
    script = [1, 1, 19, 19, 3, 3, 3, 3, 5, 5, 4, 3, 3, 6, 6, 1]
    for training in (True, False):
        rng = ScriptedRng(script)
        layout = paper_layout(cfg, rng, training)
        assert layout == ([(3, 3), (5, 5)], None, [(6, 6)], [1])
        assert ("random",) not in rng.calls and not rng.integers_left
        assert rng.calls.count(("integers", 1, 18, None)) == 1 and rng.calls[-1] == ("integers", 0, 4, 1)


def test_paper_sampler_diagonal_is_placed_in_training_only_and_is_forbidden_then():
    cfg = EnvConfig.for_size(20, n_static=2, n_dynamic=1)
    script = [3, 3, 5, 5, 6, 7, 7, 6, 6, 0]  # n = 6 → diagonal (7,7); dynamic draws (7,7), (6,6)
    rng = ScriptedRng(script, randoms=[0.5])
    assert paper_layout(cfg, rng, training=True) == ([(3, 3), (5, 5), (7, 7)], (7, 7), [(6, 6)], [0])
    rng = ScriptedRng(script, randoms=[0.5])
    assert paper_layout(cfg, rng, training=False) == ([(3, 3), (5, 5)], None, [(7, 7)], [6])
    rng = ScriptedRng(script, randoms=[0.95])  # u ≥ 0.9: not placed even in training
    assert paper_layout(cfg, rng, training=True) == ([(3, 3), (5, 5)], None, [(7, 7)], [6])


def test_paper_sampler_without_static_obstacles_draws_no_diagonal():
    rng = ScriptedRng([4, 5, 2])
    layout = paper_layout(EnvConfig.for_size(20, n_static=0, n_dynamic=1), rng, training=True)
    assert layout == ([], None, [(4, 5)], [2]) and not rng.integers_left
    assert ("random",) not in rng.calls and ("integers", 1, 18, None) not in rng.calls


def test_paper_sampler_gives_up_with_a_clear_error():
    class StuckOnStart(ScriptedRng):
        def integers(self, low, high=None, size=None):
            self.calls.append(("integers", low, high, size))
            return np.ones(size, dtype=np.int64)

    rng = StuckOnStart([])
    with pytest.raises(ConfigError, match="placed only 0 of 6 static obstacles after 40000 random draws"):
        paper_layout(EnvConfig(), rng, training=True)
    assert sum(size for _, _, _, size in rng.calls) == 2 * 40000  # x and y of 40000 cells


def paper_layout_one_draw_at_a_time(seed, training, cfg):
    """The authors' procedure written out plainly, one scalar draw at a time."""
    rng, g, reserved = np.random.default_rng(seed), cfg.size, {cfg.start, cfg.goal}

    def cells(count, forbidden):
        kept = []
        while len(kept) < count:
            x = int(rng.integers(0, g))
            y = int(rng.integers(0, g))
            if (x, y) not in forbidden and (x, y) not in kept:
                kept.append((x, y))
        return kept

    static = cells(cfg.n_static, reserved)
    diagonal = None
    if cfg.n_static > 0:
        n = int(rng.integers(1, g - 2))
        cell = (cfg.start[0] + n, cfg.start[1] + n)
        if cell not in reserved and cell not in static and rng.random() < cfg.diagonal_prob and training:
            diagonal = cell
    static += [diagonal] if diagonal else []
    dynamic = cells(cfg.n_dynamic, reserved | set(static))
    return static, diagonal, dynamic, rng.integers(0, 4, size=cfg.n_dynamic).tolist()


@pytest.mark.parametrize("size", [20, 30, 40])
def test_paper_layouts_match_one_draw_at_a_time(size):
    cfg = EnvConfig.for_size(size)
    for training in (True, False):
        env = GridNavEnv(cfg, training=training)
        for seed in range(200):
            env.reset(seed=seed)
            got = (list(env.static_obstacles), env.diagonal_obstacle, env.dynamic_positions, env.dynamic_directions)
            assert got == paper_layout_one_draw_at_a_time(seed, training, cfg)


@pytest.mark.parametrize("size", [20, 30, 40])
def test_paper_layouts_keep_every_obstacle_off_forbidden_cells(size):
    cfg = EnvConfig.for_size(size)
    for seed in range(150):
        train_env, test_env = GridNavEnv(cfg, training=True), GridNavEnv(cfg, training=False)
        train_env.reset(seed=seed)
        test_env.reset(seed=seed)
        for env in (train_env, test_env):
            static = env.static_obstacles
            assert len(set(static)) == len(static) == cfg.n_static + (env.diagonal_obstacle is not None)
            assert cfg.start not in static and cfg.goal not in static
            assert all(0 <= x < size and 0 <= y < size for x, y in (*static, *env.dynamic_positions))
            forbidden = {cfg.start, cfg.goal, *static}  # static includes the placed diagonal
            assert len(set(env.dynamic_positions)) == cfg.n_dynamic
            assert not forbidden & set(env.dynamic_positions)
            assert all(d in range(4) for d in env.dynamic_directions)
        diagonal = train_env.diagonal_obstacle
        if diagonal is not None:
            assert diagonal == train_env.static_obstacles[-1]
            assert diagonal[0] == diagonal[1] and 2 <= diagonal[0] <= size - 2
        assert train_env.static_obstacles[: cfg.n_static] == test_env.static_obstacles


@pytest.mark.parametrize(
    "seed,training,static,diagonal,dynamic,directions",
    [
        (2000, True, [(0, 10), (3, 11), (4, 0), (4, 13), (11, 7), (13, 0)], None, [(17, 19)], [1]),
        (0, True, [(0, 16), (5, 7), (6, 3), (10, 2), (12, 11), (16, 15), (17, 17)], (17, 17), [(19, 7)], [2]),
        (0, False, [(0, 16), (5, 7), (6, 3), (10, 2), (12, 11), (16, 15)], None, [(19, 7)], [2]),
    ],
)  # fmt: skip
def test_uniform_layouts_are_unchanged(seed, training, static, diagonal, dynamic, directions):
    env = make_env(training=training, layout="uniform")
    env.reset(seed=seed)
    assert env.static_obstacles == tuple(static) and env.diagonal_obstacle == diagonal
    assert (env.dynamic_positions, env.dynamic_directions) == (dynamic, directions)


def test_layout_uses_default_rng_of_the_seed():
    env = make_env(layout="uniform")
    env.reset(seed=1234)
    rng = np.random.default_rng(1234)
    free = [(x, y) for x in range(20) for y in range(20) if (x, y) not in {(1, 1), (19, 19)}]
    picks = rng.choice(len(free), size=6, replace=False)
    assert env.static_obstacles == tuple(free[i] for i in sorted(picks.tolist()))
