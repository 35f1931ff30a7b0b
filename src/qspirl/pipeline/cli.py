"""The ``qspirl`` command line: train, convert and evaluate one agent without Snakemake.

Every argument is checked before any work starts, and every error is one line: exit status 2 for
a usage error (a bad or conflicting argument), 1 for any other; ``--debug`` shows the traceback.
Only the light modules are imported here, so ``--version``, ``--help`` and ``params`` answer at
once; each subcommand imports what it needs (torch for training, conversion and evaluation).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import logging
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from .. import __version__, numerics
from ..constants import AGENTS, TEST_SEEDS, VALIDATION_SEEDS
from ..errors import QspirlError

SEED_SETS = {"validation": VALIDATION_SEEDS, "test": TEST_SEEDS}
#: A pipeline run's directory under the results directory (:data:`qspirl.pipeline.plan.RUN_DIR`, kept
#: here so that --help imports no plan; tests/unit/pipeline/test_cli.py ties the two).
RUN_DIR = "runs/{env}/{agent}/{cfg}/seed{seed}"
#: ``train`` options of the hand-typed form only: with ``--config`` the config sets them.
HAND_ONLY = ("size", "hparams", "episodes", "learning_starts")
#: The grid size a pipeline path names: ``runs/20/…``, ``qtables/20/…``, ``eval/20/…``.
PATH_SIZE = re.compile(r"(?:^|/)(?:runs|qtables|eval)/(\d+)/")
SEEDS_USAGE = "use validation, test, A-B (inclusive, A ≤ B) or a comma list a,b,c"


class UsageError(QspirlError):
    """The command line combines options that do not go together."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: the problem and where the help is, no usage block."""

    def error(self, message: str) -> NoReturn:
        """Print ``prog: error: message`` and exit with status 2."""
        self.fail(self.prog, message)

    def fail(self, prog: str, message: str) -> NoReturn:
        """Print ``prog: error: message (see prog --help)`` and exit with status 2."""
        self.exit(2, f"{prog}: error: {message} (see {prog} --help)\n")

    def parse_args(
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        """Parse as argparse does, but name the subcommand's help for an argument it does not take."""
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            prog = f"{self.prog} {parsed.command}" if getattr(parsed, "command", None) else self.prog
            self.fail(prog, f"unrecognized arguments: {' '.join(extras)}")
        return parsed


def version() -> str:
    """The installed distribution's version (package metadata), else the source tree's."""
    try:
        return importlib.metadata.version("qspirl")
    except importlib.metadata.PackageNotFoundError:
        return __version__


# ----------------------------------------------------------------------------------------------
# Argument types: each refuses a bad value with the flag's name (argparse adds "argument --x:")
# ----------------------------------------------------------------------------------------------


def _integer(text: str, minimum: int) -> int:
    """``text`` as an integer ≥ ``minimum``."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{value} is too small; give a whole number ≥ {minimum}")
    return value


def count(text: str) -> int:
    """A count: a whole number ≥ 1."""
    return _integer(text, 1)


def non_negative(text: str) -> int:
    """A whole number ≥ 0 (a seed, a number of steps)."""
    return _integer(text, 0)


def parse_hparams(text: str) -> dict:
    """``--hparams`` JSON, e.g. '{"activation": "tanh"}'."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not JSON ({exc.msg} at character {exc.pos + 1}); quote every key and string: "
            """'{"activation": "relu"}'"""
        ) from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"{text!r} is not a JSON object; give one, e.g. '{{\"hidden\": 30}}'")
    return value


def parse_seeds(text: str) -> list[int]:
    """'validation', 'test', 'A-B' (inclusive) or a comma list, refused with the usage when malformed or empty."""
    if text in SEED_SETS:
        return list(SEED_SETS[text])
    if match := re.fullmatch(r"\s*(\d+)\s*-\s*(\d+)\s*", text):
        first, last = int(match.group(1)), int(match.group(2))
        if last < first:
            raise argparse.ArgumentTypeError(f"{text!r} is an empty range; {SEEDS_USAGE}")
        return list(range(first, last + 1))
    parts = text.split(",")
    if not all(re.fullmatch(r"\s*\d+\s*", part) for part in parts):
        raise argparse.ArgumentTypeError(f"{text!r} is not a seed list; {SEEDS_USAGE}")
    return [int(part) for part in parts]


# ----------------------------------------------------------------------------------------------
# train
# ----------------------------------------------------------------------------------------------


def pick_candidate(config: Mapping[str, Any], env: int, agent: str, candidate: str | None) -> tuple[str, dict]:
    """Config id and key-sorted hyperparameters (as the pipeline stores them) of ``agent``'s candidate
    at ``env``: the only one, or the one named ``candidate``."""
    from .config import candidates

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


def _from_config(args: argparse.Namespace, agent: str) -> tuple[list[Any], Any, Any]:
    """The pipeline's runs of the merged configs, one per seed (RunSpecs into the pipeline's run
    directories), and their env and train configs."""
    from .config import env_config_of, train_config_of
    from .plan import Plan
    from .validation import load_config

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
    configured = [int(seed) for seed in config["seeds"]["train"]]
    seeds = args.seeds or [configured[0] if args.seed is None else args.seed]
    unknown = [seed for seed in seeds if seed not in configured]
    if unknown:
        listed = ", ".join(map(str, unknown))
        flag = f"--seeds {args.seeds_text}: {listed}" if args.seeds else f"--seed {listed}"
        raise UsageError(
            f"{flag} not in the config's seeds.train {configured}; "
            f"add {'them' if len(unknown) > 1 else 'it'} with an overlay config"
        )
    cid, _ = pick_candidate(config, args.env, agent, args.candidate)
    plan, results = Plan.of(config), args.out or Path("results")
    runs = [plan.run_spec(args.env, agent, cid, seed, results) for seed in dict.fromkeys(seeds)]
    return runs, env_config_of(config, args.env), train_config_of(config)


def _hand_typed(args: argparse.Namespace, agent: str) -> tuple[list[Any], Any, Any]:
    """The one run of hand-typed hyperparameters, each checked now (the size, the hyperparameters, the budget)."""
    from ..agents.hparams import build_params
    from ..env.grid import EnvConfig
    from ..errors import ConfigError
    from ..training.bundles import RunSpec
    from ..training.config import TrainConfig

    if args.env is not None or args.candidate is not None:
        raise UsageError("--env and --candidate need --config; without one, give --size and --hparams")
    if args.out is None:
        raise UsageError("train without --config needs --out RUN_DIR")
    if args.seeds is not None:
        raise UsageError("--seeds needs --config (without one, --out is one run's directory); give --seed")
    hparams = args.hparams or {}
    overrides = {"episodes": args.episodes} if args.episodes is not None else {}
    if args.learning_starts is not None:
        overrides["learning_starts"] = args.learning_starts
    try:
        build_params(agent, hparams)
        env_config, train_config = EnvConfig.for_size(args.size or 20), TrainConfig(**overrides)
    except ConfigError as exc:
        raise UsageError(str(exc)) from exc
    return [RunSpec(agent, hparams, 1 if args.seed is None else args.seed, args.out)], env_config, train_config


def cmd_train(args: argparse.Namespace) -> None:
    """Train the runs (one per seed) in one bundle, keeping the finished ones; print every run's model."""
    if args.agent is not None and args.agent_option is not None:
        raise UsageError("give the agent once: either as the first argument or as --agent")
    if args.seed is not None and args.seeds is not None:
        raise UsageError("give --seed or --seeds, not both")
    agent = args.agent or args.agent_option
    if agent is None:
        raise UsageError(f"train needs an agent ({', '.join(AGENTS)})")
    runs, env_config, train_config = (_from_config if args.config else _hand_typed)(args, agent)
    todo = [run for run in runs if args.force or not (run.out_dir / "model.pt").exists()]
    for finished in (run.out_dir / "model.pt" for run in runs if run not in todo):
        print(f"{finished} exists: this run is finished and is kept; --force trains it again", file=sys.stderr)
    if todo:
        _light_torch()
        from ..training.trainer import train_bundle

        train_bundle(todo, env_config, train_config, progress=not args.quiet)
    for run in runs:
        print(run.out_dir / "model.pt")


# ----------------------------------------------------------------------------------------------
# qtable, evaluate, params
# ----------------------------------------------------------------------------------------------


def cmd_qtable(args: argparse.Namespace) -> None:
    _light_torch()
    from ..artefacts import provenance
    from ..training.conversion import build_qtable, load_model
    from ..training.qtable import save_qtable

    size = load_model(args.model)["env"]["size"]
    table = build_qtable(args.model, args.encoding_seed, encoding_draws=args.encoding_draws)
    conversion = {"encoding_seed": args.encoding_seed, "encoding_draws": args.encoding_draws}
    meta = provenance({"model": str(args.model), **conversion}, seed=args.encoding_seed)
    print(save_qtable(args.out, table, {**meta, **conversion, "size": size}))


def table_size(path: Path, meta: Mapping[str, Any]) -> int | None:
    """The grid size a Q-table was trained on: its recorded ``size``, else the one its pipeline path
    or its source model's path names (``runs/20/…``, ``qtables/20/…``); None when nothing says."""
    if meta.get("size") is not None:
        return int(meta["size"])
    config = meta.get("config") if isinstance(meta.get("config"), Mapping) else {}
    for where in (path.resolve().as_posix(), str(meta.get("source", "")), str(config.get("model", ""))):
        if match := PATH_SIZE.search(where):
            return int(match.group(1))
    return None


def cmd_evaluate(args: argparse.Namespace) -> None:
    _light_torch()
    from ..artefacts import provenance, write_parquet
    from ..constants import PROTOCOLS
    from ..env.grid import EnvConfig
    from ..evaluation import metrics
    from ..evaluation.evaluate import evaluate_policy
    from ..training.qtable import load_qtable

    table, meta = load_qtable(args.qtable)
    recorded = table_size(args.qtable, meta)
    if recorded is None and args.size is None:
        raise UsageError(f"{args.qtable} records no grid size; give the one it was trained on with --size")
    if recorded is not None and args.size is not None and args.size != recorded:
        raise UsageError(
            f"--size {args.size} does not match the {recorded}×{recorded} grid {args.qtable} was trained on"
        )
    size = recorded if recorded is not None else args.size
    episodes = evaluate_policy(table, EnvConfig.for_size(size), args.seeds)
    summary = {protocol: metrics.summarize(metrics.of_protocol(episodes, protocol)) for protocol in PROTOCOLS}
    if args.out:
        config = {"qtable": str(args.qtable), "seeds": args.seeds_text, "size": size}
        write_parquet(args.out, episodes, provenance(config))
    print(json.dumps({"size": size, **summary}, indent=2))


def cmd_params(_: argparse.Namespace) -> None:
    from ..agents.sizes import parameter_counts

    for agent, number in parameter_counts().items():
        print(f"{agent:7s} {number:6d}")


def _light_torch() -> None:
    """Import torch only now, on the pinned thread count (docs/reproducibility.md), as the pipeline's jobs."""
    numerics.pin_threads()


# ----------------------------------------------------------------------------------------------
# The parser and the entry point
# ----------------------------------------------------------------------------------------------


class _SeedsAction(argparse.Action):
    """Keep ``--seeds``' text (recorded in the provenance) beside its parsed list."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any, option: Any = None):
        namespace.seeds_text = values
        try:
            setattr(namespace, self.dest, parse_seeds(values))
        except argparse.ArgumentTypeError as exc:
            parser.error(f"argument --seeds: {exc}")


def parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    top = Parser(prog="qspirl", description=__doc__.split("\n\n")[0])
    top.add_argument("--version", action="version", version=f"qspirl {version()}")
    top.add_argument("-v", "--verbose", action="store_true", help="log progress messages")
    top.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "train",
        help="train one agent; writes model.pt, train_log.parquet, meta.json",
        description="Either runs of the pipeline (--config, --env, --agent, --seed or --seeds: the same run "
        "directories and the same models, bit for bit, as Snakemake's train jobs; several seeds train in one "
        "bundle) or hand-typed hyperparameters (AGENT --size --hparams --out). A run directory that holds a "
        "finished model.pt is kept unless --force.",
    )
    p.add_argument("agent", nargs="?", choices=AGENTS, help="the agent (or --agent)")
    p.add_argument("--agent", dest="agent_option", choices=AGENTS, help="the agent (or the first argument)")
    p.add_argument(
        "--config",
        type=Path,
        action="append",
        metavar="YAML",
        help="a pipeline config; repeat for overlays, merged in order as Snakemake's --configfile "
        "(the Snakefile reads config/config.yaml first, so list it first)",
    )
    p.add_argument("--env", type=count, help="with --config: the grid size, one of the config's envs")
    p.add_argument("--candidate", metavar="ID", help="with --config: the config id, when the agent has several")
    p.add_argument("--size", type=count, help="without --config: grid size (20, 30, 40; default 20)")
    p.add_argument("--hparams", type=parse_hparams, help='without --config: JSON, e.g. \'{"activation": "relu"}\'')
    p.add_argument(
        "--seed", type=non_negative, help="training seed r (default: the config's first seeds.train, else 1)"
    )
    p.add_argument(
        "--seeds",
        action=_SeedsAction,
        metavar="SEEDS",
        help="with --config: several training seeds of seeds.train ('A-B' or 'a,b,c'), trained in one bundle",
    )
    p.add_argument("--episodes", type=count, help="without --config: number of training episodes (default 800)")
    p.add_argument(
        "--learning-starts", type=non_negative, help="without --config: environment steps before the first update"
    )
    p.add_argument(
        "--out",
        type=Path,
        help="with --config: the results directory (default results), the run goes to "
        f"OUT/{RUN_DIR}; without: the run directory",
    )
    p.add_argument("--force", action="store_true", help="train again even if the run directory holds a finished model")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train, seeds=None, seeds_text=None)

    p = sub.add_parser("qtable", help="convert a trained model into its 2560×5 Q-table (.npz)")
    p.add_argument("model", type=Path, help="model.pt of a run")
    p.add_argument("--encoding-seed", type=non_negative, default=0, help="seed of the Poisson realisation (spiking)")
    p.add_argument(
        "--encoding-draws",
        type=count,
        default=1,
        help="realisations averaged per state (spiking agents; the authors' 10)",
    )
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=cmd_qtable)

    p = sub.add_parser("evaluate", help="greedy episodes from a Q-table, both protocols; prints SR, SPL, PL, TR ± SE")
    p.add_argument("qtable", type=Path, help="a Q-table .npz (qspirl qtable writes one)")
    p.add_argument("--size", type=count, help="the grid size; default: the one the table records (must match)")
    p.add_argument(
        "--seeds",
        action=_SeedsAction,
        default=list(TEST_SEEDS),
        help="'validation', 'test', 'A-B' or 'a,b,c' (default test)",
    )
    p.add_argument("--out", type=Path, help="write the per-episode Parquet here")
    p.set_defaults(func=cmd_evaluate, seeds_text="test")

    p = sub.add_parser("params", help="print each agent's number of trainable parameters")
    p.set_defaults(func=cmd_params)
    return top


def one_line(exc: BaseException) -> str:
    """The exception's message on one line (YAML and JSON messages span several)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qspirl`` console script: 0 on success, 2 for a usage error, 1 for any other
    error, 130 when interrupted (Ctrl-C)."""
    args = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(message)s")
    try:
        args.func(args)
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(
            f"qspirl {args.command}: interrupted; the same command resumes training from its checkpoint",
            file=sys.stderr,
        )
        return 130
    except Exception as exc:
        if args.debug:
            raise
        prefix = f"qspirl {args.command}: error"
        if isinstance(exc, UsageError):
            print(f"{prefix}: {one_line(exc)} (see qspirl {args.command} --help)", file=sys.stderr)
            return 2
        kind = "" if isinstance(exc, QspirlError) else f"{type(exc).__name__}: "
        hint = "" if isinstance(exc, QspirlError) else " (--debug shows the traceback)"
        print(f"{prefix}: {kind}{one_line(exc)}{hint}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
