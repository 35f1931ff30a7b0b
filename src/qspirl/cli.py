"""The ``qspirl`` command line: train, convert and evaluate one agent without Snakemake."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import torch

from . import metrics
from .artefacts import provenance, write_parquet
from .env import EnvConfig
from .errors import QspirlError
from .evaluate import evaluate_policy
from .models import AGENTS, parameter_counts
from .qtable import build_qtable, load_qtable, save_qtable
from .train import TEST_SEEDS, VALIDATION_SEEDS, TrainConfig, train

SEED_SETS = {"validation": VALIDATION_SEEDS, "test": TEST_SEEDS}


def _hparams(text: str) -> dict:
    """Parse ``--hparams`` JSON, e.g. '{"activation": "tanh"}'."""
    value = json.loads(text)
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("--hparams must be a JSON object")
    return value


def _seeds(text: str) -> list[int]:
    """'validation', 'test', 'A-B' (inclusive) or a comma list."""
    if text in SEED_SETS:
        return list(SEED_SETS[text])
    if "-" in text:
        first, last = (int(v) for v in text.split("-", 1))
        return list(range(first, last + 1))
    return [int(v) for v in text.split(",")]


def cmd_train(args: argparse.Namespace) -> None:
    overrides = {"episodes": args.episodes} if args.episodes else {}
    if args.learning_starts is not None:
        overrides["learning_starts"] = args.learning_starts
    model = train(
        args.agent, args.hparams, EnvConfig.for_size(args.size), TrainConfig(**overrides), args.seed,
        args.out, progress=not args.quiet,
    )  # fmt: skip
    print(model)


def cmd_qtable(args: argparse.Namespace) -> None:
    table = build_qtable(args.model, args.encoding_seed)
    meta = provenance({"model": str(args.model), "encoding_seed": args.encoding_seed}, seed=args.encoding_seed)
    print(save_qtable(args.out, table, {**meta, "encoding_seed": args.encoding_seed}))


def cmd_evaluate(args: argparse.Namespace) -> None:
    table, _ = load_qtable(args.qtable)
    seeds = _seeds(args.seeds)
    episodes = evaluate_policy(table, EnvConfig.for_size(args.size), seeds)
    summary = metrics.summarize(episodes)
    if args.out:
        write_parquet(args.out, episodes, provenance({"qtable": str(args.qtable), "seeds": args.seeds}))
    print(json.dumps(summary, indent=2))


def cmd_params(_: argparse.Namespace) -> None:
    for agent, count in parameter_counts().items():
        print(f"{agent:7s} {count:6d}")


def parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    top = argparse.ArgumentParser(prog="qspirl", description=__doc__)
    top.add_argument("-v", "--verbose", action="store_true", help="log progress messages")
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser("train", help="train one agent; writes model.pt, train_log.parquet, meta.json")
    p.add_argument("agent", choices=AGENTS)
    p.add_argument("--size", type=int, default=20, help="grid size (20, 30, 40)")
    p.add_argument("--hparams", type=_hparams, default={}, help='JSON, e.g. \'{"activation": "relu"}\'')
    p.add_argument("--seed", type=int, default=1, help="training seed r (episode k uses env seed 100000·r + k)")
    p.add_argument("--episodes", type=int, help="number of training episodes (default 800)")
    p.add_argument("--learning-starts", type=int, help="environment steps before the first update")
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("qtable", help="convert a trained model into its 2560×5 Q-table (.npz)")
    p.add_argument("model", type=Path, help="model.pt of a run")
    p.add_argument("--encoding-seed", type=int, default=0, help="seed of the Poisson realisation (spiking agents)")
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=cmd_qtable)

    p = sub.add_parser("evaluate", help="greedy episodes from a Q-table; prints SR, SPL, PL, TR ± SE")
    p.add_argument("qtable", type=Path)
    p.add_argument("--size", type=int, default=20)
    p.add_argument("--seeds", default="test", help="'validation', 'test', 'A-B' or 'a,b,c' (default test)")
    p.add_argument("--out", type=Path, help="write the per-episode Parquet here")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("params", help="print each agent's number of trainable parameters")
    p.set_defaults(func=cmd_params)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qspirl`` console script."""
    args = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(message)s")
    torch.set_num_threads(1)
    try:
        args.func(args)
    except QspirlError as exc:
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
