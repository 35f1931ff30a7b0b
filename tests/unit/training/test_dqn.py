"""The DQN learner of a bundle (paper §III-C): replay of stored spike trains, learning starts,
target syncs, per-run clipping, runs leaving."""

import numpy as np
import pytest
import torch

from qspirl.agents.replay import ReplayBuffer
from qspirl.training.config import TrainConfig
from qspirl.training.dqn import DQNLearner, clip_per_run

SNN = {"f_max": 100, "num_steps": 5, "dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01}
MLP = {"activation": "relu"}


def one_step(learner, state, following, action=2, reward=-1.0, done=False):
    """Observe, store and learn one transition for every run of the learner."""
    runs = range(len(learner))
    first = learner.observe(runs, [state] * len(learner))
    second = learner.observe(runs, [following] * len(learner))
    learner.store([(s, action, reward, n, done) for s, n in zip(first, second, strict=True)])
    return first, second, learner.update()


def test_spiking_agent_replays_the_spike_train_it_acted_on():
    """stored: one Poisson draw per visited state, used for the action and replayed by every update."""
    learner = DQNLearner("snn", [SNN], TrainConfig(learning_starts=0, batch_size=4), [1])
    generator_state = learner.spikes[0].get_state()
    (first,), (second,), _ = one_step(learner, 5, 9)
    assert not torch.equal(learner.spikes[0].get_state(), generator_state)
    after_update = learner.spikes[0].get_state()
    learner.update()
    assert torch.equal(learner.spikes[0].get_state(), after_update)  # learning drew no new spikes
    batch = learner.buffers[0].sample(4, np.random.default_rng(0))
    for spikes, following in zip(batch["spikes"].swapaxes(0, 1), batch["next_spikes"].swapaxes(0, 1), strict=True):
        np.testing.assert_array_equal(spikes, first.spikes)
        np.testing.assert_array_equal(following, second.spikes)
    fresh = DQNLearner("snn", [SNN], TrainConfig(spike_replay="fresh"), [1])
    assert fresh.observe([0], [5])[0].spikes is None and fresh.buffers[0].fields == ReplayBuffer.FIELDS


def test_no_update_before_learning_starts_then_one_loss_per_run_and_step():
    config = TrainConfig(learning_starts=3, batch_size=2, buffer_size=8, target_sync=100)
    learner = DQNLearner("mlp", [MLP, MLP], config, [1, 2])
    losses = [one_step(learner, step, step + 1)[2] for step in range(5)]
    assert losses[:3] == [None, None, None]
    assert all(len(loss) == 2 and all(isinstance(x, float) for x in loss) for loss in losses[3:])


def test_the_target_networks_follow_the_online_ones_every_target_sync_steps():
    config = TrainConfig(learning_starts=0, batch_size=1, buffer_size=8, target_sync=3)
    learner = DQNLearner("mlp", [MLP, MLP], config, [1, 2])

    def same() -> bool:
        return all(torch.equal(p, t) for p, t in zip(learner.params, learner.target, strict=True))

    assert same()
    for step in range(1, 4):
        one_step(learner, step, step + 1, action=1, reward=1.0)
        learner.sync()
        assert same() == (step == 3)


def test_the_same_seed_gives_the_same_learner_and_its_state_round_trips():
    config = TrainConfig(learning_starts=0, batch_size=2, buffer_size=8)
    first, second = (DQNLearner("snn", [SNN], config, [4]) for _ in range(2))
    for learner in (first, second):
        for step in range(3):
            one_step(learner, step, step + 1, action=0, reward=0.5, done=step == 2)
    probe = first.observe([0], [7])
    np.testing.assert_array_equal(first.q_values(probe), second.q_values(probe))
    restored = DQNLearner("snn", [SNN], config, [9])
    restored.load_state_dict(first.state_dict())
    assert restored.steps == first.steps == 3
    probe = first.observe([0], [11])
    np.testing.assert_array_equal(restored.q_values(probe), first.q_values(probe))


@pytest.mark.parametrize("max_norm", [0.5, 1e3])
def test_clipping_is_torchs_clip_grad_norm_for_each_run(max_norm):
    generator = torch.Generator().manual_seed(0)
    grads = [torch.randn(3, 4, 5, generator=generator), torch.randn(3, 7, generator=generator)]
    expected = []
    for run in range(3):
        params = [torch.nn.Parameter(torch.zeros_like(g[run])) for g in grads]
        for param, g in zip(params, grads, strict=True):
            param.grad = g[run].clone()
        torch.nn.utils.clip_grad_norm_(params, max_norm)
        expected.append([param.grad for param in params])
    clip_per_run(grads, max_norm)
    for run in range(3):
        for g, want in zip(grads, expected[run], strict=True):
            torch.testing.assert_close(g[run], want, rtol=1e-6, atol=0)


def test_a_run_leaving_keeps_the_others_exactly():
    """Runs 0 and 2 after run 1 left equal a learner that never had run 1."""
    config = TrainConfig(learning_starts=0, batch_size=2, buffer_size=16)
    three = DQNLearner("mlp", [MLP] * 3, config, [1, 2, 3])
    two = DQNLearner("mlp", [MLP] * 2, config, [1, 3])
    for step in range(4):
        one_step(three, step, step + 1)
        one_step(two, step, step + 1)
    three.keep([0, 2])
    for step in range(4, 8):
        one_step(three, step, step + 1)
        one_step(two, step, step + 1)
    for kept, alone in zip(three.params, two.params, strict=True):
        assert torch.equal(kept, alone)
