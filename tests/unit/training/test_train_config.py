"""The training hyperparameters (paper §III-C) and the run's seeded streams."""

import math

import pytest

from qspirl.errors import ConfigError
from qspirl.training.config import TrainConfig, run_streams


def test_default_train_config_matches_the_paper():
    cfg = TrainConfig()
    assert (cfg.episodes, cfg.gamma, cfg.buffer_size, cfg.batch_size, cfg.target_sync) == (800, 0.9, 100_000, 128, 500)
    assert (cfg.lr, cfg.grad_clip, cfg.learning_starts) == (0.005, 1.0, 1000)
    assert (cfg.tau0, cfg.tau_decay, cfg.tau_min, cfg.epsilon) == (1.0, 0.999, 0.05, 0.01)
    assert (cfg.tau_schedule, cfg.explore_valid_only, cfg.tabular_lr) == ("per_step", True, 0.005)
    assert (cfg.episode_seeds, cfg.spike_replay) == ("shared", "stored")


def test_episode_seeds_shared_by_default_per_run_as_a_switch():
    assert [TrainConfig().env_seed(run, 7) for run in (1, 3)] == [7, 7]
    assert TrainConfig(episode_seeds="per_run").env_seed(3, 7) == 300_007
    with pytest.raises(ConfigError, match="train.episode_seeds='every' is unknown; choose one of shared, per_run"):
        TrainConfig(episode_seeds="every")


def test_temperature_decays_per_step_to_its_floor():
    cfg = TrainConfig()
    assert cfg.temperature(episode=0, step=1) == pytest.approx(0.999)
    assert cfg.temperature(episode=0, step=1000) == pytest.approx(0.999**1000)
    floor_step = math.ceil(math.log(0.05) / math.log(0.999))  # 2995: "about 3,000 steps"
    assert cfg.temperature(0, floor_step - 1) > 0.05 and cfg.temperature(0, floor_step) == 0.05
    per_episode = TrainConfig(tau_schedule="per_episode")
    assert per_episode.temperature(episode=10, step=5000) == pytest.approx(0.999**10)
    assert per_episode.temperature(episode=799, step=1) > 0.44  # never near its floor in 800 episodes


def test_training_seeds_never_touch_validation_or_test_seeds():
    TrainConfig().check_seeds(1)
    with pytest.raises(ConfigError, match="overlap the reserved seeds 1000..1099"):
        TrainConfig(episodes=1500).check_seeds(1)
    with pytest.raises(ConfigError, match="overlap the reserved seeds 1000..1099"):
        TrainConfig(episodes=1500, episode_seeds="per_run").check_seeds(0)


def test_bad_train_config_is_named():
    with pytest.raises(ConfigError, match="train.episodes"):
        TrainConfig(episodes=-1)
    with pytest.raises(ConfigError, match="warmup"):
        TrainConfig.from_dict({"warmup": 3})


def test_run_streams_are_independent_and_seeded():
    a, b = run_streams(1), run_streams(1)
    assert [s.generate_state(2).tolist() for s in a.values()] == [s.generate_state(2).tolist() for s in b.values()]
    states = [tuple(s.generate_state(2)) for s in run_streams(1).values()] + [
        tuple(run_streams(2)["explore"].generate_state(2))
    ]
    assert len(set(states)) == len(states)
