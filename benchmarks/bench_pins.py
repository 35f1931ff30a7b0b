"""What the numeric pins cost: training steps/s per agent, pinned against native, in the same run.

Run: python benchmarks/bench_pins.py [--repeats N] [--rounds N]
A training step is one action and one DQN update (batch 128, T = 20 for the spiking agents), timed
on a learner with a filled replay buffer (benchmarks/bench_train.py's), in CPU time (this machine is
shared): fixed work, so both settings time the same operations, which a short training run would
not (other bits, other episodes).
Numerics: each figure comes from a fresh process, pinned (docs/reproducibility.md) or native
(``QSPIRL_NATIVE_NUMERICS=1``: the CPU's own MKL and ATen dispatch), both on one intra-op thread so
that the ratio is the pins' code paths alone; the two take turns in every round, which lets them
share this machine's drift. The tabular agent is left out: the pins touch none of its arithmetic.
"""

import argparse
import statistics
import subprocess
import sys
import time

from qspirl import numerics

numerics.pin()

import numpy as np  # noqa: E402  (after the pins)
from bench_train import CASES, ready_learner, update  # noqa: E402

AGENTS = ("mlp", "snn", "qmlp", "qsnn")


def child(agent: str, repeats: int) -> None:
    """Print this process's training steps/s of ``agent``: ``repeats`` actions and updates per CPU second."""
    numerics.pin_threads(1)
    learner = ready_learner(agent, CASES[agent])
    states = np.random.default_rng(0).integers(2560, size=repeats).tolist()
    start = time.process_time()
    for state in states:
        learner.q_values(learner.observe([0], [state]))
        update(learner)
    print(repeats / (time.process_time() - start))


def rate(agent: str, repeats: int, native: bool) -> float:
    """Steps/s of one fresh training process, pinned or native."""
    environ = numerics.without_pins()
    if native:
        environ[numerics.OPT_OUT] = "1"
    command = [sys.executable, __file__, "--child", agent, "--repeats", str(repeats)]
    return float(subprocess.run(command, env=environ, capture_output=True, text=True, check=True).stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--agents", nargs="+", choices=AGENTS, default=list(AGENTS))
    parser.add_argument("--child", choices=AGENTS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.repeats)
        return
    print(f"cpu: {numerics.cpu_model()}; pins: {numerics.ENV_PINS}")
    print(f"{'agent':8s} {'native steps/s':>15s} {'pinned steps/s':>15s} {'pinned/native':>14s}")
    for agent in args.agents:
        rates: dict[bool, list[float]] = {True: [], False: []}
        for _ in range(args.rounds):
            for native in (True, False):
                rates[native].append(rate(agent, args.repeats, native))
        native, pinned = statistics.median(rates[True]), statistics.median(rates[False])
        print(f"{agent:8s} {native:15.0f} {pinned:15.0f} {pinned / native:14.2f}")


if __name__ == "__main__":
    main()
