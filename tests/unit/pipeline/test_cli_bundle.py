"""``qspirl train --config … --seeds``: several seeds of one candidate trained as one bundle, into the
pipeline's run directories, finished runs kept unless --force."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
import yaml

from qspirl.pipeline import cli, plan
from qspirl.pipeline.cli import main
from qspirl.training.bundles import RunSpec

ROOT = Path(__file__).resolve().parents[3]
DEFAULT = ROOT / "config" / "config.yaml"


@pytest.fixture
def seeds(tmp_path) -> Path:
    """config/smoke.yaml on two episodes and four training seeds, as an overlay of config/config.yaml."""
    config = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())
    config["train"]["episodes"] = 2
    config["seeds"]["train"] = [1, 2, 3, 4]
    path = tmp_path / "seeds.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


@pytest.fixture
def bundles(monkeypatch) -> list[list[RunSpec]]:
    """The bundles ``qspirl train`` hands the trainer (nothing is trained)."""
    called: list[list[RunSpec]] = []

    def train_bundle(runs, env_config, train_config, progress=False):
        called.append(list(runs))
        return [run.out_dir / "model.pt" for run in runs]

    monkeypatch.setattr("qspirl.training.trainer.train_bundle", train_bundle)
    return called


def argv(seeds: Path, out: Path, *extra: str) -> list[str]:
    return ["train", "--config", str(DEFAULT), "--config", str(seeds), "--env", "20", "--agent", "mlp",
            "--candidate", "act-tanh", "--out", str(out), "--quiet", *extra]  # fmt: skip


def run_dir(out: Path, seed: int) -> Path:
    return out / "runs" / "20" / "mlp" / "act-tanh" / f"seed{seed}"


def test_the_run_directory_is_the_workflows():
    assert cli.RUN_DIR == plan.RUN_DIR


def test_several_seeds_are_one_bundle_in_the_pipelines_run_directories(tmp_path, seeds, bundles, capsys):
    assert main(argv(seeds, tmp_path, "--seeds", "1-3")) == 0
    [bundle] = bundles
    assert [(run.agent, run.seed, run.out_dir) for run in bundle] == [
        ("mlp", seed, run_dir(tmp_path, seed)) for seed in (1, 2, 3)
    ]
    assert all(run.resolved() == {"activation": "tanh", "hidden": 30} for run in bundle)
    assert capsys.readouterr().out.split() == [str(run_dir(tmp_path, seed) / "model.pt") for seed in (1, 2, 3)]


def test_one_seed_is_a_bundle_of_one(tmp_path, seeds, bundles):
    assert main(argv(seeds, tmp_path, "--seed", "2")) == 0
    assert [[run.seed for run in bundle] for bundle in bundles] == [[2]]
    assert main(argv(seeds, tmp_path, "--seeds", "4,1,4")) == 0
    assert [run.seed for run in bundles[1]] == [4, 1]


def test_finished_runs_are_kept_unless_forced(tmp_path, seeds, bundles, capsys):
    finished = run_dir(tmp_path, 2) / "model.pt"
    finished.parent.mkdir(parents=True)
    finished.write_bytes(b"")
    assert main(argv(seeds, tmp_path, "--seeds", "1-3")) == 0
    assert [run.seed for run in bundles[0]] == [1, 3]
    captured = capsys.readouterr()
    assert f"{finished} exists: this run is finished and is kept" in captured.err
    assert len(captured.out.split()) == 3
    assert main(argv(seeds, tmp_path, "--seeds", "2")) == 0 and len(bundles) == 1
    assert main(argv(seeds, tmp_path, "--seeds", "1-3", "--force")) == 0
    assert [run.seed for run in bundles[1]] == [1, 2, 3]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--seeds", "3-6"], "--seeds 3-6: 5, 6 not in the config's seeds.train [1, 2, 3, 4]; add them"),
        (["--seeds", "1-2", "--seed", "1"], "give --seed or --seeds, not both"),
        (["--seeds", "x"], "argument --seeds: 'x' is not a seed list"),
        (["--seed", "7"], "--seed 7 not in the config's seeds.train [1, 2, 3, 4]; add it"),
    ],
)
def test_seeds_not_configured_are_refused_before_any_training(tmp_path, seeds, bundles, capsys, extra, message):
    try:
        status = main(argv(seeds, tmp_path, *extra))
    except SystemExit as exited:  # argparse refuses a malformed value itself
        status = exited.code
    assert status == 2 and message in capsys.readouterr().err
    assert not bundles and not (tmp_path / "runs").exists()


def test_seeds_need_a_config(tmp_path, bundles, capsys):
    assert main(["train", "qtable", "--seeds", "1-2", "--out", str(tmp_path / "run")]) == 2
    assert "--seeds needs --config" in capsys.readouterr().err and not bundles


def test_a_tiny_bundle_trains_each_seed_into_its_run(tmp_path, seeds):
    command = ["train", "qtable", "--config", str(DEFAULT), "--config", str(seeds), "--env", "20",
               "--seeds", "1-2", "--out", str(tmp_path), "--quiet"]  # fmt: skip
    assert main(command) == 0
    for seed in (1, 2):
        payload = torch.load(tmp_path / "runs/20/qtable/tabular" / f"seed{seed}" / "model.pt", weights_only=False)
        assert payload["seed"] == seed and payload["train"]["episodes"] == 2
