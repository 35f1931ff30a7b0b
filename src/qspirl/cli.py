"""The ``qspirl`` command line: train, convert and evaluate one agent without Snakemake."""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import logging
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

from . import __version__, metrics
from .artefacts import provenance, write_parquet
from .config import candidates, env_config_of, load_config, train_config_of
from .env import EnvConfig
from .errors import QspirlError
from .evaluate import PROTOCOLS, evaluate_policy
from .metrics import of_protocol
from .models import parameter_counts
from .names import AGENTS, TEST_SEEDS, VALIDATION_SEEDS
from .qtable import build_qtable, load_qtable, save_qtable
from .train import TrainConfig, train

SEED_SETS = {"validation": VALIDATION_SEEDS, "test": TEST_SEEDS}
#: A pipeline run's directory under the results directory (workflow/rules/common.smk ``RUN``).
RUN_DIR = "runs/{env}/{agent}/{cfg}/seed{seed}"
#: ``train`` options of the hand-typed form only: with ``--config`` the config sets them.
HAND_ONLY = ("size", "hparams", "episodes", "learning_starts")


class UsageError(QspirlError):
    """The command line combines options that do not go together."""


def version() -> str:
    """The installed distribution's version (package metadata), else the source tree's."""
    try:
        return importlib.metadata.version("qspirl")
    except importlib.metadata.PackageNotFoundError:
        return __version__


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


def pick_candidate(config: Mapping[str, Any], env: int, agent: str, candidate: str | None) -> tuple[str, dict]:
    """Config id and key-sorted hyperparameters (as the pipeline stores them) of ``agent``'s candidate
    at ``env``: the only one, or the one named ``candidate``."""
    found = candidates(config, env, agent)
    if candidate is None and len(found) > 1:
        raise UsageError(
            f"{agent} has {len(found)} candidates at env {env}; pick one with --candidate: {', '.join(found)}"
        )
    cid = candidate if candidate is not None else next(iter(found))
    if cid not in found:
        raise UsageError(
            f"--candidate {cid} is not a candidate of {agent} at env {env}; configured: {', '.join(found)}"
        )
    return cid, dict(sorted(found[cid].items()))


def _train_from_config(args: argparse.Namespace, agent: str) -> Path:
    """The pipeline's train job ``{out}/runs/{env}/{agent}/{cfg}/seed{seed}`` of the merged configs."""
    given = [f"--{name.replace('_', '-')}" for name in HAND_ONLY if getattr(args, name) is not None]
    if given:
        raise UsageError(f"{', '.join(given)} cannot be combined with --config; the config sets them")
    if args.env is None:
        raise UsageError("train --config needs --env SIZE (one of the config's envs)")
    config = load_config(*args.config)
    envs = [int(size) for size in config["envs"]]
    if args.env not in envs:
        raise UsageError(f"--env {args.env} is not in the config's envs {envs}")
    if agent not in config["agents"]:
        raise UsageError(f"agent {agent} is not in the config's agents {list(config['agents'])}")
    seeds = [int(seed) for seed in config["seeds"]["train"]]
    seed = seeds[0] if args.seed is None else args.seed
    if seed not in seeds:
        raise UsageError(f"--seed {seed} is not in the config's seeds.train {seeds}; add it with an overlay config")
    cid, hparams = pick_candidate(config, args.env, agent, args.candidate)
    out = (args.out or Path("results")) / RUN_DIR.format(env=args.env, agent=agent, cfg=cid, seed=seed)
    env_config, train_config = env_config_of(config, args.env), train_config_of(config)
    return train(agent, hparams, env_config, train_config, seed, out, progress=not args.quiet)


def cmd_train(args: argparse.Namespace) -> None:
    if args.agent is not None and args.agent_option is not None:
        raise UsageError("give the agent once: either as the first argument or as --agent")
    agent = args.agent or args.agent_option
    if agent is None:
        raise UsageError(f"train needs an agent ({', '.join(AGENTS)})")
    if args.config:
        print(_train_from_config(args, agent))
        return
    if args.env is not None or args.candidate is not None:
        raise UsageError("--env and --candidate need --config; without one, give --size and --hparams")
    if args.out is None:
        raise UsageError("train without --config needs --out RUN_DIR")
    overrides = {"episodes": args.episodes} if args.episodes else {}
    if args.learning_starts is not None:
        overrides["learning_starts"] = args.learning_starts
    model = train(
        agent, args.hparams or {}, EnvConfig.for_size(args.size or 20), TrainConfig(**overrides),
        1 if args.seed is None else args.seed, args.out, progress=not args.quiet,
    )  # fmt: skip
    print(model)


def cmd_qtable(args: argparse.Namespace) -> None:
    table = build_qtable(args.model, args.encoding_seed, encoding_draws=args.encoding_draws)
    conversion = {"encoding_seed": args.encoding_seed, "encoding_draws": args.encoding_draws}
    meta = provenance({"model": str(args.model), **conversion}, seed=args.encoding_seed)
    print(save_qtable(args.out, table, {**meta, **conversion}))


def cmd_evaluate(args: argparse.Namespace) -> None:
    table, _ = load_qtable(args.qtable)
    seeds = _seeds(args.seeds)
    episodes = evaluate_policy(table, EnvConfig.for_size(args.size), seeds)
    summary = {protocol: metrics.summarize(of_protocol(episodes, protocol)) for protocol in PROTOCOLS}
    if args.out:
        write_parquet(args.out, episodes, provenance({"qtable": str(args.qtable), "seeds": args.seeds}))
    print(json.dumps(summary, indent=2))


def cmd_params(_: argparse.Namespace) -> None:
    for agent, count in parameter_counts().items():
        print(f"{agent:7s} {count:6d}")


def parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    top = argparse.ArgumentParser(prog="qspirl", description=__doc__)
    top.add_argument("--version", action="version", version=f"qspirl {version()}")
    top.add_argument("-v", "--verbose", action="store_true", help="log progress messages")
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "train",
        help="train one agent; writes model.pt, train_log.parquet, meta.json",
        description="Either one run of the pipeline (--config, --env, --agent: the same run directory "
        "and the same model, bit for bit, as Snakemake's train job) or hand-typed hyperparameters "
        "(AGENT --size --hparams --out).",
    )
    p.add_argument("agent", nargs="?", choices=AGENTS, help="the agent (or --agent)")
    p.add_argument("--agent", dest="agent_option", choices=AGENTS, help="the agent (or the first argument)")
    p.add_argument("--config", type=Path, action="append", metavar="YAML",
                   help="a pipeline config; repeat for overlays, merged in order as Snakemake's --configfile "
                   "(the Snakefile reads config/config.yaml first, so list it first)")  # fmt: skip
    p.add_argument("--env", type=int, help="with --config: the grid size, one of the config's envs")
    p.add_argument("--candidate", metavar="ID", help="with --config: the config id, when the agent has several")
    p.add_argument("--size", type=int, help="without --config: grid size (20, 30, 40; default 20)")
    p.add_argument("--hparams", type=_hparams, help='without --config: JSON, e.g. \'{"activation": "relu"}\'')
    p.add_argument("--seed", type=int,
                   help="training seed r (default: the config's first seeds.train, else 1)")  # fmt: skip
    p.add_argument("--episodes", type=int, help="without --config: number of training episodes (default 800)")
    p.add_argument("--learning-starts", type=int, help="without --config: environment steps before the first update")
    p.add_argument("--out", type=Path,
                   help="with --config: the results directory (default results), the run goes to "
                   f"OUT/{RUN_DIR}; without: the run directory")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("qtable", help="convert a trained model into its 2560×5 Q-table (.npz)")
    p.add_argument("model", type=Path, help="model.pt of a run")
    p.add_argument("--encoding-seed", type=int, default=0, help="seed of the Poisson realisation (spiking agents)")
    p.add_argument("--encoding-draws", type=int, default=1,
                   help="realisations averaged per state (spiking agents; the authors' 10)")  # fmt: skip
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=cmd_qtable)

    p = sub.add_parser("evaluate", help="greedy episodes from a Q-table, both protocols; prints SR, SPL, PL, TR ± SE")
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
