"""The command line: --version, python -m qspirl, and one pipeline run trained from its config."""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

import qspirl
from qspirl.agents import sizes
from qspirl.artefacts import parquet_meta
from qspirl.env.grid import EnvConfig
from qspirl.pipeline.cli import main, table_size
from qspirl.pipeline.config import candidates, env_config_of, train_config_of
from qspirl.pipeline.validation import load_config
from qspirl.training.config import TrainConfig
from qspirl.training.trainer import train

ROOT = Path(__file__).resolve().parents[3]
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
    assert got["train"]["episodes"] == 3 and got["hparams"] == {"activation": "relu", "hidden": 30}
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
        (["--candidate", "act-relu", "--seed", "2"], "--seed 2 not in the config's seeds.train [1]"),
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


# ----------------------------------------------------------------------------------------------
# Every argument checked before any work; every error one line (2: usage, 1: other)
# ----------------------------------------------------------------------------------------------


def one_error_line(capsys) -> str:
    """The single line a failed command wrote to stderr (nothing on stdout, no traceback)."""
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    return lines[0]


def test_an_unknown_option_names_the_subcommands_help(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["evaluate", "t.npz", "--env", "20"])
    assert exited.value.code == 2
    assert one_error_line(capsys) == (
        "qspirl evaluate: error: unrecognized arguments: --env 20 (see qspirl evaluate --help)"
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "qtable", "--episodes", "0"], "argument --episodes: 0 is too small; give a whole number ≥ 1"),
        (["train", "qtable", "--size", "0"], "argument --size: 0 is too small"),
        (["train", "qtable", "--seed", "x"], "argument --seed: 'x' is not a whole number"),
        (["evaluate", "t.npz", "--seeds", "2000-1999"], "'2000-1999' is an empty range; use validation, test, A-B"),
        (["evaluate", "t.npz", "--seeds", "abc"], "argument --seeds: 'abc' is not a seed list"),
        (["evaluate", "t.npz", "--seeds", "2000,,2001"], "'2000,,2001' is not a seed list"),
        (["train", "mlp", "--hparams", "{activation: relu}"], "argument --hparams: '{activation: relu}' is not JSON"),
        (["train", "mlp", "--hparams", "[1]"], "argument --hparams: '[1]' is not a JSON object"),
    ],
)
def test_a_malformed_argument_is_a_one_line_usage_error(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exited:
        main([*argv, "--out", str(tmp_path / "run")])
    assert exited.value.code == 2
    line = one_error_line(capsys)
    assert message in line and line.startswith("qspirl ") and line.endswith("--help)")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "mlp", "--hparams", '{"activation": "gelu"}'], "activation='gelu' is invalid for mlp"),
        (["train", "mlp", "--size", "25"], "env.size=25 has no default obstacle counts"),
        (["train", "mlp", "--learning-starts", "5", "--hparams", '{"hidden": 0}'], "hidden=0 is invalid"),
    ],
)
def test_hand_typed_values_are_checked_before_training(tmp_path, capsys, argv, message):
    assert main([*argv, "--out", str(tmp_path / "run")]) == 2
    assert message in one_error_line(capsys)
    assert not (tmp_path / "run").exists()


def test_a_yaml_error_names_the_file_and_line(tmp_path, capsys):
    bad = tmp_path / "overlay.yaml"
    bad.write_text("train:\n  episodes: 3\n bad: [\n")
    assert main(["train", "mlp", "--config", str(bad), "--env", "20"]) == 1
    assert f"{bad}:3:2: not valid YAML" in one_error_line(capsys)
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n")
    assert main(["train", "mlp", "--config", str(listed), "--env", "20"]) == 1
    assert "holds a list, not a mapping" in one_error_line(capsys)


def test_a_finished_run_is_kept_unless_forced(tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["train", "qtable", "--episodes", "2", "--out", str(run), "--quiet"]
    assert main(argv) == 0
    capsys.readouterr()
    before = (run / "model.pt").stat().st_mtime_ns
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == str(run / "model.pt")
    assert "is finished and is kept; --force trains it again" in captured.err
    assert (run / "model.pt").stat().st_mtime_ns == before
    assert main([*argv, "--force"]) == 0
    assert (run / "model.pt").stat().st_mtime_ns != before


def test_evaluate_takes_the_size_from_the_table_and_refuses_another(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "qtable", "--size", "30", "--episodes", "2", "--out", str(run), "--quiet"]) == 0
    assert main(["qtable", str(run / "model.pt"), "--out", str(run / "q.npz")]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(run / "q.npz"), "--seeds", "2000-2001", "--out", str(tmp_path / "e.parquet")]) == 0
    assert json.loads(capsys.readouterr().out)["size"] == 30
    assert parquet_meta(tmp_path / "e.parquet")["config"] == {
        "qtable": str(run / "q.npz"),
        "seeds": "2000-2001",
        "size": 30,
    }
    episodes = pd.read_parquet(tmp_path / "e.parquet")
    assert max(max(cell) for path in episodes["agent_path"] for cell in path) < 30
    assert main(["evaluate", str(run / "q.npz"), "--size", "20", "--seeds", "2000"]) == 2
    assert "--size 20 does not match the 30×30 grid" in one_error_line(capsys)
    bare = tmp_path / "bare.npz"
    np.savez(bare, q=np.zeros((2560, 5)), meta=np.array("{}"))
    assert main(["evaluate", str(bare), "--seeds", "2000"]) == 2
    assert "records no grid size; give the one it was trained on with --size" in one_error_line(capsys)
    assert main(["evaluate", str(bare), "--seeds", "2000", "--size", "20"]) == 0


def test_a_pipeline_tables_size_is_read_from_its_path():
    assert table_size(Path("results/qtables/40/qsnn.npz"), {}) == 40
    assert table_size(Path("q.npz"), {"config": {"model": "results/runs/30/mlp/act-relu/seed1/model.pt"}}) == 30
    assert table_size(Path("q.npz"), {"size": 20, "source": "results/runs/30/x/y/seed1/qtable.npz"}) == 20
    assert table_size(Path("q.npz"), {}) is None


def test_a_file_of_the_wrong_kind_is_named_and_kept(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "qtable", "--episodes", "2", "--out", str(run), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(run / "model.pt")]) == 1
    line = one_error_line(capsys)
    assert "it is a trained model (model.pt); `qspirl qtable MODEL --out TABLE.npz` converts it" in line
    assert "delete" not in line and (run / "model.pt").exists()


def test_an_unexpected_error_is_one_line_and_debug_shows_the_traceback(tmp_path, capsys, monkeypatch):
    def broken(_):
        raise RuntimeError("something\nbroke")

    monkeypatch.setattr("qspirl.pipeline.cli.cmd_params", broken)
    assert main(["params"]) == 1
    assert one_error_line(capsys) == "qspirl params: error: RuntimeError: something broke (--debug shows the traceback)"
    with pytest.raises(RuntimeError):
        main(["--debug", "params"])

    def interrupted(_):
        raise KeyboardInterrupt

    monkeypatch.setattr("qspirl.pipeline.cli.cmd_params", interrupted)
    assert main(["params"]) == 130
    assert "interrupted; the same command resumes training from its checkpoint" in one_error_line(capsys)


@pytest.mark.parametrize("argv", [["--version"], ["--help"], ["params"], ["train", "--help"]])
def test_the_quick_answers_import_no_torch(argv):
    code = f"import sys; from qspirl.pipeline.cli import main\ntry: main({argv!r})\nexcept SystemExit: pass\n"
    code += "print('torch' in sys.modules)"
    env = {**os.environ, "PYTHONPATH": str(Path(qspirl.__file__).parents[1])}
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert result.stdout.splitlines()[-1] == "False"


@pytest.mark.parametrize(
    ("agent", "hparams"),
    [("qtable", {}), ("mlp", {}), ("snn", {}), ("qmlp", {}), ("qsnn", {}), ("mlp", {"hidden": 7}),
     ("snn", {"hidden": 12, "neuron": "exact"}), ("qmlp", {"n_qubits": 4, "n_layers": 2}), ("qsnn", {"hidden": 9})],
)  # fmt: skip
def test_params_counts_without_torch_are_the_built_networks(agent, hparams):
    from qspirl.agents import networks as models

    built = 2560 * 5 if agent == "qtable" else models.count_parameters(models.build_network(agent, hparams))
    assert sizes.parameter_count(agent, hparams) == built
    assert sizes.parameter_counts() == models.parameter_counts()
