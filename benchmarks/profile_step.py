"""Milliseconds of one DQN update (batch 128) and one greedy action for one agent, on one core.

Run: python benchmarks/profile_step.py qsnn --num-steps 20
A quick probe for profiling work; benchmarks/bench_train.py gives the full table.
Numerics: pinned (``import qspirl``, docs/reproducibility.md), one intra-op thread.
"""

import argparse

from qspirl import numerics

numerics.pin()

from bench_train import SPIKING, ready_learner, step_costs  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("agent", nargs="?", default="qsnn", choices=["mlp", "snn", "qmlp", "qsnn"])
    parser.add_argument("--num-steps", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    numerics.pin_threads()
    hparams = {**SPIKING, "num_steps": args.num_steps} if "snn" in args.agent else {"activation": "relu"}
    update, action = step_costs(ready_learner(args.agent, hparams), args.repeats)
    print(f"{args.agent}: update {update:.2f} ms, action {action:.2f} ms")


if __name__ == "__main__":
    main()
