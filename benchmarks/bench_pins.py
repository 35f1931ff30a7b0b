"""What the numeric pins cost: training steps/s per agent, pinned against native, in the same run.

Run: python benchmarks/bench_pins.py [--episodes N] [--rounds N]
Numerics: each figure comes from a fresh process, pinned (docs/reproducibility.md) or native
(``QSPIRL_NATIVE_NUMERICS=1``: the CPU's own MKL and ATen dispatch), both on one intra-op thread so
that the ratio is the pins' code paths alone; the two take turns in every round, which lets them
share this machine's drift. The rate excludes the process's start (it is read from the training log).
"""

import argparse
import statistics
import subprocess
import sys
import tempfile

from qspirl import numerics

AGENTS = ("qtable", "mlp", "snn", "qmlp", "qsnn")
SPIKING = {"f_max": 100, "num_steps": 20, "dt": 0.1, "tau_mem": 0.04, "tau_syn": 0.01}
HPARAMS = {"qtable": {}, "mlp": {"activation": "relu"}, "snn": SPIKING, "qmlp": {"activation": "relu"}, "qsnn": SPIKING}


def child(agent: str, episodes: int) -> None:
    """Train ``agent`` briefly on 20×20 (learning from step 200) and print its environment steps/s."""
    import pandas as pd

    from qspirl.env import EnvConfig
    from qspirl.train import TrainConfig, train

    numerics.pin_threads(1)
    config = TrainConfig(episodes=episodes, learning_starts=200, checkpoint_every=10_000)
    with tempfile.TemporaryDirectory() as out:
        train(agent, HPARAMS[agent], EnvConfig.for_size(20), config, seed=1, out_dir=out)
        log = pd.read_parquet(f"{out}/train_log.parquet")
    print(log["steps"].sum() / log["wall_time"].iloc[-1])


def rate(agent: str, episodes: int, native: bool) -> float:
    """Steps/s of one fresh training process, pinned or native."""
    environ = numerics.without_pins()
    if native:
        environ[numerics.OPT_OUT] = "1"
    command = [sys.executable, __file__, "--child", agent, "--episodes", str(episodes)]
    return float(subprocess.run(command, env=environ, capture_output=True, text=True, check=True).stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--agents", nargs="+", choices=AGENTS, default=list(AGENTS))
    parser.add_argument("--child", choices=AGENTS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.episodes)
        return
    print(f"cpu: {numerics.cpu_model()}; pins: {numerics.ENV_PINS}")
    print(f"{'agent':8s} {'native steps/s':>15s} {'pinned steps/s':>15s} {'pinned/native':>14s}")
    for agent in args.agents:
        rates: dict[bool, list[float]] = {True: [], False: []}
        for _ in range(args.rounds):
            for native in (True, False):
                rates[native].append(rate(agent, args.episodes, native))
        native, pinned = statistics.median(rates[True]), statistics.median(rates[False])
        print(f"{agent:8s} {native:15.0f} {pinned:15.0f} {pinned / native:14.2f}")


if __name__ == "__main__":
    main()
