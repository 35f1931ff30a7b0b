"""The command line: --version, python -m qspirl, and one pipeline run trained from its config."""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import pandas as pd
import pytest
import torch
import yaml

import qspirl
from qspirl.cli import main
from qspirl.config import candidates, env_config_of, load_config, train_config_of
from qspirl.env import EnvConfig
from qspirl.train import TrainConfig, train

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "config" / "config.yaml"
#: train_log.parquet columns that measure time, not learning.
TIMING = ["wall_time"]


@pytest.fixture
def smoke(tmp_path) -> Path:
    """config/smoke.yaml on three episodes, as an overlay of config/config.yaml (``make smoke``)."""
    config = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())
    config["train"]["episodes"] = 3
    path = tmp_path / "smoke.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def test_version_comes_from_the_package_metadata(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["--version"])
    assert exited.value.code == 0
    assert capsys.readouterr().out == f"qspirl {importlib.metadata.version('qspirl')}\n"


def test_python_dash_m_runs_the_command_line():
    env = {**os.environ, "PYTHONPATH": str(Path(qspirl.__file__).parents[1])}
    result = subprocess.run([sys.executable, "-m", "qspirl", "--version"], env=env, capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout == f"qspirl {importlib.metadata.version('qspirl')}\n"


def test_train_from_the_config_is_the_pipelines_run_bit_for_bit(tmp_path, smoke):
    out = tmp_path / "results"
    argv = ["train", "--config", str(DEFAULT), "--config", str(smoke), "--env", "20", "--agent", "mlp",
            "--candidate", "act-relu", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    run = out / "runs" / "20" / "mlp" / "act-relu" / "seed1"
    assert sorted(p.name for p in run.iterdir()) == ["meta.json", "model.pt", "train_log.parquet"]
    # What workflow/rules/common.smk and train.smk pass to workflow/scripts/train.py for this job.
    config = load_config(DEFAULT, smoke)
    hparams = dict(sorted(candidates(config, 20, "mlp")["act-relu"].items()))
    env_config = EnvConfig.from_dict(env_config_of(config, 20).to_dict())
    train_config = TrainConfig.from_dict(asdict(train_config_of(config)))
    expected = train("mlp", hparams, env_config, train_config, 1, tmp_path / "expected")
    got, want = (torch.load(path, weights_only=False) for path in (run / "model.pt", expected))
    assert {k: got[k] for k in ("agent", "hparams", "env", "train", "seed")} == {
        k: want[k] for k in ("agent", "hparams", "env", "train", "seed")
    }
    assert got["train"]["episodes"] == 3 and got["hparams"] == {"activation": "relu"}
    assert got["state_dict"].keys() == want["state_dict"].keys()
    for key, tensor in want["state_dict"].items():
        assert torch.equal(got["state_dict"][key], tensor), key
    logs = [pd.read_parquet(path / "train_log.parquet").drop(columns=TIMING) for path in (run, expected.parent)]
    pd.testing.assert_frame_equal(*logs)
    assert logs[0]["mean_loss"].notna().any()  # the DQN updates ran, so equal weights mean equal training


def test_train_from_the_config_picks_the_only_candidate_and_the_first_seed(tmp_path, smoke):
    assert main(["train", "qtable", "--config", str(DEFAULT), "--config", str(smoke), "--env", "20",
                 "--out", str(tmp_path), "--quiet"]) == 0  # fmt: skip
    assert (tmp_path / "runs" / "20" / "qtable" / "tabular" / "seed1" / "model.pt").exists()


@pytest.mark.parametrize(
    "extra,message",
    [
        ([], "pick one with --candidate: act-relu, act-tanh"),
        (["--candidate", "act-gelu"], "act-gelu is not a candidate of mlp at env 20; configured: act-relu, act-tanh"),
        (["--candidate", "act-relu", "--seed", "2"], "--seed 2 is not in the config's seeds.train [1]"),
        (["--candidate", "act-relu", "--episodes", "5"], "--episodes cannot be combined with --config"),
    ],
)
def test_train_from_the_config_says_what_is_wrong(tmp_path, smoke, capsys, extra, message):
    argv = ["train", "--config", str(DEFAULT), "--config", str(smoke), "--env", "20", "--agent", "mlp",
            "--out", str(tmp_path), *extra]  # fmt: skip
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_train_from_the_config_needs_a_configured_env_and_agent(tmp_path, smoke, capsys):
    base = ["train", "--config", str(DEFAULT), "--config", str(smoke), "--out", str(tmp_path)]
    assert main([*base, "--agent", "mlp"]) == 2 and "needs --env" in capsys.readouterr().err
    assert main([*base, "--env", "30", "--agent", "mlp"]) == 2
    assert "--env 30 is not in the config's envs [20]" in capsys.readouterr().err


def test_the_hand_typed_form_still_trains_into_its_run_directory(tmp_path, capsys):
    assert main(["train", "qtable", "--size", "20", "--episodes", "2", "--out", str(tmp_path / "run"), "--quiet"]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "run" / "model.pt")
    payload = torch.load(tmp_path / "run" / "model.pt", weights_only=False)
    assert payload["train"]["episodes"] == 2 and payload["seed"] == 1 and payload["env"]["size"] == 20
    assert main(["train", "qtable", "--env", "20", "--out", str(tmp_path / "x")]) == 2
    assert "--env and --candidate need --config" in capsys.readouterr().err
    assert main(["train", "qtable"]) == 2 and "needs --out" in capsys.readouterr().err
