"""The shared constants of qspirl.constants: one definition each, used by every module that needs them."""

from pathlib import Path

import pytest
import torch
import yaml

from qspirl import constants as names
from qspirl.agents import hparams
from qspirl.agents import networks as models
from qspirl.env import grid as env
from qspirl.env import state
from qspirl.errors import ConfigError
from qspirl.training import qtable
from qspirl.training import trainer as train
from qspirl.training.config import TrainConfig

ROOT = Path(__file__).resolve().parents[2]


def test_the_actions_are_the_papers_five():
    assert names.ACTION_TURNS == (-2, -1, 0, 1, 2) and names.NUM_ACTIONS == 5 and names.FORWARD_ACTION == 2
    assert env.GridNavEnv().action_space.n == names.NUM_ACTIONS
    assert qtable.TABLE_SHAPE == (2560, names.NUM_ACTIONS)


@pytest.mark.parametrize("agent", hparams.NETWORK_AGENTS)
def test_every_network_outputs_one_q_value_per_action(agent):
    x = torch.from_numpy(state.one_hot_table()[:3].copy())
    q = models.build_network(agent, {})(x, generator=torch.Generator().manual_seed(0))
    assert q.shape == (3, names.NUM_ACTIONS)


def test_the_default_config_tests_and_validates_on_the_reserved_seeds():
    seeds = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["seeds"]
    for name, reserved in (("validation", names.VALIDATION_SEEDS), ("test", names.TEST_SEEDS)):
        assert range(seeds[name]["first"], seeds[name]["first"] + seeds[name]["count"]) == reserved


def test_training_refuses_the_reserved_seeds_of_names():
    first = names.VALIDATION_SEEDS[0]
    TrainConfig(episodes=first).check_seeds(0)  # environment seeds 0 .. first - 1
    with pytest.raises(ConfigError, match=f"reserved seeds {first}..{names.VALIDATION_SEEDS[-1]}"):
        TrainConfig(episodes=first + 1).check_seeds(0)
    assert not hasattr(train, "VALIDATION_SEEDS") and not hasattr(models, "N_ACTIONS")  # no second copy
