"""Training speed per agent on one core: ms per DQN update (batch 128), ms per action, env steps/s.

Run: python benchmarks/bench_train.py [--repeats N] [--rounds N] [--episodes N]
For QMLP and QSNN (T = 20) the same figures with ``quantum_backend: pennylane`` are measured in
the same run, in alternating rounds, and printed as a ratio (issue target: a QSNN training step
≥ 10× faster with torch).
Numerics: pinned (``import qspirl``, docs/reproducibility.md), one intra-op thread, as in training;
benchmarks/bench_pins.py measures what the pins cost.
"""

import argparse
import statistics
import time

from qspirl import numerics

numerics.pin()

import numpy as np  # noqa: E402  (after the pins)
import pandas as pd  # noqa: E402

from qspirl.env.grid import EnvConfig  # noqa: E402
from qspirl.training.config import TrainConfig  # noqa: E402
from qspirl.training.dqn import DQNLearner  # noqa: E402
from qspirl.training.trainer import train  # noqa: E402

SPIKING = {"f_max": 100, "num_steps": 20, "dt": 0.1, "tau_mem": 0.04, "tau_syn": 0.01}
CASES = {
    "mlp": {"activation": "relu"},
    "snn": SPIKING,
    "qmlp": {"activation": "relu"},
    "qsnn": SPIKING,
    "qmlp/pennylane": {"activation": "relu", "quantum_backend": "pennylane"},
    "qsnn/pennylane": {**SPIKING, "quantum_backend": "pennylane"},
}


def median_ms(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` in milliseconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times)


def ready_learner(agent: str, hparams: dict) -> DQNLearner:
    """A learner with a replay buffer of 1000 random transitions (observed as in training: spiking
    agents store each state's spike train), one update already done (warm-up)."""
    learner = DQNLearner(agent, [hparams], TrainConfig(learning_starts=0), seeds=[1])
    rng = np.random.default_rng(0)
    for _ in range(1000):
        (state,), (following,) = (learner.observe([0], [int(s)]) for s in rng.integers(2560, size=2))
        learner.buffers[0].add(state, int(rng.integers(5)), 1.0, following, False)
    update(learner)
    return learner


def update(learner: DQNLearner) -> float:
    """One gradient step on a replay batch, as in training (a bundle of one)."""
    batch = learner.buffers[0].sample(learner.config.batch_size, learner.samplers[0])
    return learner._update({name: value[None] for name, value in batch.items()})[0]


def step_costs(learner: DQNLearner, repeats: int, seed: int = 0) -> tuple[float, float]:
    """(ms per update, ms per action: observing the state and its Q-values), medians over ``repeats`` calls."""
    states = np.random.default_rng(seed).integers(2560, size=repeats).tolist()
    update_ms = median_ms(lambda: update(learner), repeats)
    action = median_ms(lambda: learner.q_values(learner.observe([0], [states.pop()])), repeats)
    return update_ms, action


def interleaved_costs(learners: dict[str, DQNLearner], repeats: int, rounds: int) -> dict[str, tuple[float, float]]:
    """Per learner the median over ``rounds`` of :func:`step_costs`, the learners taking turns in
    every round: this machine's speed drifts by tens of percent over minutes, and taking turns lets
    a torch figure and its PennyLane counterpart share the drift."""
    samples: dict[str, list[tuple[float, float]]] = {name: [] for name in learners}
    for round_ in range(rounds):
        for name, learner in learners.items():
            samples[name].append(step_costs(learner, repeats if "pennylane" not in name else 3, seed=round_))
    return {
        name: (statistics.median(u for u, _ in rows), statistics.median(a for _, a in rows))
        for name, rows in samples.items()
    }


def training_rate(agent: str, hparams: dict, episodes: int, out: str) -> float:
    """Environment steps per second of a short 20×20 training run that learns from step 200."""
    config = TrainConfig(episodes=episodes, learning_starts=200, checkpoint_every=10_000)
    train(agent, hparams, EnvConfig.for_size(20), config, seed=1, out_dir=out)
    log = pd.read_parquet(f"{out}/train_log.parquet")
    return log["steps"].sum() / log["wall_time"].iloc[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--out", default="/tmp/qspirl-bench")
    args = parser.parse_args()
    numerics.pin_threads()
    learners = {name: ready_learner(name.split("/")[0], hparams) for name, hparams in CASES.items()}
    costs = interleaved_costs(learners, args.repeats, args.rounds)
    print(f"{'agent':16s} {'update ms':>10s} {'action ms':>10s} {'step ms':>9s} {'train steps/s':>14s}")
    for name, hparams in CASES.items():
        update, action = costs[name]
        agent = name.split("/")[0]
        rate = (
            float("nan") if "pennylane" in name else training_rate(agent, hparams, args.episodes, f"{args.out}/{name}")
        )
        print(f"{name:16s} {update:10.2f} {action:10.2f} {update + action:9.2f} {rate:14.0f}")
    for agent in ("qmlp", "qsnn"):
        ratio = sum(costs[f"{agent}/pennylane"]) / sum(costs[agent])
        print(f"{agent}: training step (action + update) torch vs pennylane: {ratio:.1f}× faster (target ≥ 10×)")


if __name__ == "__main__":
    main()
