"""Golden digests: sha256 of each agent's trained weights and Q-table after the smoke budgets.

``python tests/golden/compute.py`` prints them as JSON; ``--write`` replaces tests/golden/digests.json.
Write only for an intended change of the numbers (a new default, a new lock): the golden tests exist
to catch every unintended one. Pins the numerics first, as every training process does.
"""

from __future__ import annotations

from qspirl import numerics

numerics.pin()

import argparse  # noqa: E402  (after the pins: nothing below may import torch first)
import hashlib  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from qspirl.constants import AGENTS  # noqa: E402
from qspirl.env.grid import EnvConfig  # noqa: E402
from qspirl.pipeline.config import candidates, train_config_of  # noqa: E402
from qspirl.pipeline.validation import load_config  # noqa: E402
from qspirl.training.config import TrainConfig  # noqa: E402
from qspirl.training.conversion import build_qtable, load_model  # noqa: E402
from qspirl.training.trainer import train  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DIGESTS = Path(__file__).with_name("digests.json")
SMOKE = load_config(ROOT / "config" / "smoke.yaml")
#: The first candidate of each agent in config/smoke.yaml, at its first grid size (20).
HPARAMS = {agent: next(iter(candidates(SMOKE, 20, agent).values())) for agent in AGENTS}
SEED = 1
ENCODING_SEED = 0


def smoke_train_config() -> TrainConfig:
    """The training budgets of config/smoke.yaml."""
    return train_config_of(SMOKE)


def sha256_tensors(tensors: dict[str, torch.Tensor]) -> str:
    """sha256 over name, dtype, shape and raw bytes of each tensor, in sorted name order."""
    digest = hashlib.sha256()
    for name in sorted(tensors):
        tensor = tensors[name].detach().cpu().contiguous()
        digest.update(f"{name}|{tensor.dtype}|{tuple(tensor.shape)}|".encode())
        digest.update(tensor.numpy().tobytes())
    return digest.hexdigest()


def agent_digests(agent: str, out_dir: Path) -> dict[str, str]:
    """Train ``agent`` on the smoke budgets into ``out_dir``; digests of its weights and Q-table."""
    numerics.pin_threads()
    model = train(agent, HPARAMS[agent], EnvConfig.for_size(20), smoke_train_config(), SEED, out_dir)
    payload = load_model(model, agent)
    weights = {"table": payload["table"]} if agent == "qtable" else payload["state_dict"]
    table = np.ascontiguousarray(build_qtable(model, ENCODING_SEED, agent), dtype=np.float64)
    return {"weights": sha256_tensors(weights), "qtable": hashlib.sha256(table.tobytes()).hexdigest()}


def compute(agents: list[str]) -> dict[str, dict[str, str]]:
    """The digests of ``agents``, each trained in a fresh temporary directory."""
    with tempfile.TemporaryDirectory() as tmp:
        return {agent: agent_digests(agent, Path(tmp) / agent) for agent in agents}


def main(argv: list[str] | None = None) -> int:
    """Print the digests as JSON; with ``--write``, replace the committed ones (intended changes only)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", nargs="+", choices=list(HPARAMS), default=list(HPARAMS))
    parser.add_argument("--write", action="store_true", help=f"replace {DIGESTS.relative_to(ROOT)}")
    args = parser.parse_args(argv)
    digests = compute(args.agents)
    if args.write:
        if set(args.agents) != set(HPARAMS):
            parser.error("--write needs every agent")
        made_with = {"torch": torch.__version__, "numpy": np.__version__, **numerics.report()}
        DIGESTS.write_text(json.dumps({"made_with": made_with, "digests": digests}, indent=2) + "\n")
    json.dump(digests, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
