"""Training throughput of the bundled trainer: environment steps per second summed over the runs of
a bundle of K seeds, for each agent at its selected 20×20 hyperparameters, on one thread.

Run: python benchmarks/bench_bundle.py [--sizes 1 5 16 64] [--agents mlp snn qmlp qsnn] [--steps N]
[--device cpu|cuda] [--hparam KEY=VALUE ...] (``--hparam num_steps=30``: the selected configuration at T = 30)
[--roofline]
Each bundle trains K seeds for a few episodes with learning from step 128 on (one batch-128
update per run and step, as in training after its first 1,000 steps), so the figure is the
steady-state cost of a step; K = 1 is the single-run trainer (a bundle of one), measured in the
same process, and every other K is printed as a ratio against it. Numerics pinned, as in training.
``--device cuda`` trains every bundle on the GPU (``train.device``), its K = 1 included, so the
ratios are the GPU's own; run it again without the option for the CPU's. The quantum agents'
circuit runs on its native kernels; ``QSPIRL_VQC_KERNELS=torch`` measures them on the torch ones.
``--roofline`` also prints what the aim at K = 16 (:data:`AIMS`, against the K = 1 measured here)
leaves a run's step, and the rate its matrix products alone would need in that time, beside the
core's AVX2 and AVX-512 peaks: where the products cannot fit, no bundling reaches the aim.
"""

import argparse
import os
import tempfile
from pathlib import Path
from unittest import mock

from qspirl import numerics

numerics.pin()

import pandas as pd  # noqa: E402  (after the pins)
import torch  # noqa: E402
import yaml  # noqa: E402
from torch.utils.flop_counter import FlopCounterMode  # noqa: E402

from qspirl.agents import linear_native  # noqa: E402
from qspirl.numerics import core_ghz  # noqa: E402
from qspirl.pipeline.config import candidates, env_config_of, read_yaml  # noqa: E402
from qspirl.training.bundles import RunSpec  # noqa: E402
from qspirl.training.config import TrainConfig  # noqa: E402
from qspirl.training.trainer import train_bundle  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"
#: Each agent's aim at K = 16, as a multiple of its single run's throughput.
AIMS = {"mlp": 8.0, "snn": 8.0, "qmlp": 2.0, "qsnn": 2.0}
#: Single-precision operations a cycle of one core at each vector width: two multiply-add pipes
#: (or one multiply and one add pipe) of 8 lanes (AVX2) or 16 (AVX-512, as on Zen 5's full-width units).
PEAK_FLOP_PER_CYCLE = {"AVX2": 32, "AVX-512": 64}


def throughput(
    agent: str, hparams: dict, size: int, env_size: int, steps: int, device: str = "cpu"
) -> tuple[float, float, float]:
    """(environment steps per second summed over the bundle, seconds of its training loop, mean steps a
    run) for K = ``size`` seeds. The loop's time is the last training log's ``wall_time``: writing the artefacts
    (provenance reads every package's version) is left out."""
    config = read_yaml(CONFIG)
    env = env_config_of(config, env_size)
    train = TrainConfig(episodes=episodes_for(steps), learning_starts=128, checkpoint_every=10_000, device=device)
    with tempfile.TemporaryDirectory() as tmp:
        runs = [RunSpec(agent, hparams, seed, Path(tmp) / f"seed{seed}") for seed in range(1, size + 1)]
        train_bundle(runs, env, train)
        logs = [pd.read_parquet(run.out_dir / "train_log.parquet").iloc[-1] for run in runs]
    seconds = max(float(log["wall_time"]) for log in logs)
    steps_done = sum(int(log["total_steps"]) for log in logs)
    return steps_done / seconds, seconds, steps_done / size


def products_flops(agent: str, hparams: dict, env_size: int, steps: int = 400) -> tuple[float, float]:
    """(FLOPs of a run's matrix products for one action, for one batch-128 update): two one-run trainings
    counted by torch's FlopCounterMode, one acting only and one learning from step 128. It counts the
    products torch runs with ``QSPIRL_LINEAR_KERNELS=torch`` (the Linear layers', which the native kernels
    compute in another order, and any in the circuit's torch code), not the native circuit, the LIF
    recursions or any elementwise operation."""
    env = env_config_of(read_yaml(CONFIG), env_size)
    counted = []
    with mock.patch.dict(os.environ, {linear_native.SWITCH: "torch"}):
        for learning_starts in (10**9, 128):
            train = TrainConfig(episodes=episodes_for(steps), learning_starts=learning_starts, checkpoint_every=10_000)
            with tempfile.TemporaryDirectory() as tmp, FlopCounterMode(display=False) as counter:
                run = RunSpec(agent, hparams, 1, Path(tmp) / "seed1")
                train_bundle([run], env, train)
                done = int(pd.read_parquet(run.out_dir / "train_log.parquet")["total_steps"].iloc[-1])
            counted.append((counter.get_total_flops(), done))
    (acting, acting_steps), (learning, learning_steps) = counted
    if learning_steps <= 128:
        raise SystemExit(f"{steps} steps' episodes gave {learning_steps} steps, no update to count: give more")
    per_action = acting / acting_steps
    return per_action, (learning - per_action * learning_steps) / (learning_steps - 128)


def roofline(agent: str, hparams: dict, env_size: int, single_rate: float) -> None:
    """Print what the aim at K = 16 leaves a run-step and the rate the products would need in it."""
    per_action, per_update = products_flops(agent, hparams, env_size)
    budget_ms = 1e3 / (AIMS[agent] * single_rate)
    needed = (per_action + per_update) / (budget_ms * 1e6)
    ghz = core_ghz()
    peaks = (
        ", ".join(f"{width} {per_cycle * ghz:.0f}" for width, per_cycle in PEAK_FLOP_PER_CYCLE.items()) if ghz else ""
    )
    clock = f"the core's peak at its {ghz:.2f} GHz: {peaks} GFLOP/s" if ghz else "no clock in /proc/cpuinfo, no peak"
    print(
        f"{agent:6} roofline: products {(per_action + per_update) / 1e6:.2f} MFLOP a run-step (action "
        f"{per_action / 1e3:.1f} kFLOP, update {per_update / 1e6:.2f} MFLOP); the aim ({AIMS[agent]:g}× K=1 at K=16) "
        f"leaves {budget_ms:.3f} ms a run-step: {needed:.0f} GFLOP/s in the products alone, with nothing else "
        f"costing; {clock}",
        flush=True,
    )


def episodes_for(steps: int) -> int:
    """Episodes for about ``steps`` a run at 60 an episode (they end by collision, goal or the 300-step
    timeout; the early ones are shorter, so 1,500 gives 700-950 steps)."""
    return max(2, steps // 60)


def overrides(pairs: list[str]) -> dict:
    """``KEY=VALUE`` pairs as hyperparameters, each value read as YAML (``num_steps=30`` gives 30)."""
    parsed = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"--hparam takes KEY=VALUE, got {pair!r}")
        parsed[key] = yaml.safe_load(value)
    return parsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 5, 16, 64])
    parser.add_argument("--agents", nargs="+", default=["mlp", "snn", "qmlp", "qsnn"])
    parser.add_argument("--env", type=int, default=20)
    parser.add_argument(
        "--steps", type=int, default=1500,
        help="episodes for this many steps a run at 60 an episode (early ones are shorter: 1,500 gives 700-950)",
    )  # fmt: skip
    parser.add_argument("--device", choices=["cpu", "cuda"], default="cpu", help="where the bundles train")
    parser.add_argument(
        "--hparam", action="append", default=[], metavar="KEY=VALUE",
        help="replace one of the selected hyperparameters (repeatable), e.g. num_steps=30",
    )  # fmt: skip
    parser.add_argument(
        "--roofline", action="store_true",
        help="also print the products' FLOPs a run-step and the rate the aim at K = 16 would need",
    )  # fmt: skip
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = read_yaml(CONFIG)
    print(f"env {args.env}×{args.env} on {args.device}, one thread, {episodes_for(args.steps)} episodes a run; steps/s "
          "summed over the bundle")  # fmt: skip
    print(f"{'agent':6} {'K':>4} {'steps/s':>9} {'seconds':>8} {'steps/run':>9} {'× K=1':>7}")
    for agent in args.agents:
        hparams = {**next(iter(candidates(config, args.env, agent).values())), **overrides(args.hparam)}
        throughput(agent, hparams, 1, args.env, 60, args.device)  # warm-up: torch's lazy imports and first calls
        baseline = None
        for size in sorted(set(args.sizes) | {1}):
            rate, seconds, per_run = throughput(agent, hparams, size, args.env, args.steps, args.device)
            baseline = baseline or rate
            row = f"{agent:6} {size:>4} {rate:>9.0f} {seconds:>8.1f} {per_run:>9.0f} {rate / baseline:>7.2f}"
            print(row, flush=True)
        if args.roofline:
            roofline(agent, hparams, args.env, baseline)


if __name__ == "__main__":
    main()
