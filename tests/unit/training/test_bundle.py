"""The bundled trainer: a run's artefacts are the same alone, in a bundle of seeds and in a bundle
mixing configurations; a killed bundle resumes to the same bits; what cannot bundle is refused."""

from pathlib import Path

import pandas as pd
import pytest
import torch

from qspirl.env.grid import EnvConfig
from qspirl.errors import ArtefactError, ConfigError
from qspirl.training import trainer as train_module
from qspirl.training.bundles import RunSpec, bundle_key, group_bundles
from qspirl.training.config import TrainConfig
from qspirl.training.trainer import resolve_device, train_bundle

ENV20 = EnvConfig.for_size(20)
SHORT = TrainConfig(episodes=4, learning_starts=20, batch_size=16, target_sync=25, checkpoint_every=2)
#: Per agent: the run under test and another configuration it may share a bundle with.
RUNS = {
    "qtable": ({}, {}),
    "mlp": ({"activation": "relu"}, {"activation": "tanh"}),
    "snn": ({"num_steps": 5}, {"num_steps": 5, "f_max": 20, "dt": 0.05, "tau_mem": 0.04, "tau_syn": 0.005}),
    "qmlp": ({"activation": "relu", "n_layers": 2}, {"activation": "sigmoid", "n_layers": 2}),
    "qsnn": ({"num_steps": 5, "n_layers": 2}, {"num_steps": 5, "n_layers": 2, "tau_mem": 0.01, "f_max": 20}),
}

pytestmark = pytest.mark.usefixtures("one_thread")


def artefacts(out_dir: Path) -> tuple[dict, pd.DataFrame]:
    """The trained weights (or table) and the training log without its wall times."""
    model = torch.load(out_dir / "model.pt", weights_only=False)
    weights = {"table": model["table"]} if "table" in model else model["state_dict"]
    return weights, pd.read_parquet(out_dir / "train_log.parquet").drop(columns="wall_time")


def assert_same(first: Path, second: Path) -> None:
    (weights, log), (other_weights, other_log) = artefacts(first), artefacts(second)
    assert weights.keys() == other_weights.keys()
    assert all(torch.equal(value, other_weights[name]) for name, value in weights.items())
    pd.testing.assert_frame_equal(log, other_log)


@pytest.mark.parametrize("agent", list(RUNS))
def test_a_runs_artefacts_do_not_depend_on_its_bundle(agent, tmp_path):
    own, other = RUNS[agent]
    train_bundle([RunSpec(agent, own, 2, tmp_path / "alone")], ENV20, SHORT)
    seeds = [RunSpec(agent, own, seed, tmp_path / f"seeds{seed}") for seed in (1, 2, 3)]
    mixed = [RunSpec(agent, other, 5, tmp_path / "other5"), RunSpec(agent, own, 2, tmp_path / "mixed"),
             RunSpec(agent, other, 1, tmp_path / "other1")]  # fmt: skip
    train_bundle(seeds, ENV20, SHORT)
    train_bundle(mixed, ENV20, SHORT)
    assert_same(tmp_path / "alone", tmp_path / "seeds2")
    assert_same(tmp_path / "alone", tmp_path / "mixed")
    steps = {int(artefacts(tmp_path / f"seeds{s}")[1]["total_steps"].iloc[-1]) for s in (1, 2, 3)}
    assert len(steps) > 1  # the runs finished at different steps: some left the bundle early


def test_a_killed_bundle_resumes_to_the_same_models(tmp_path, monkeypatch):
    config = TrainConfig(episodes=6, learning_starts=20, batch_size=16, target_sync=25, checkpoint_every=2)
    runs = [RunSpec("snn", RUNS["snn"][0], seed, tmp_path / "ref" / f"seed{seed}") for seed in (1, 2, 3)]
    train_bundle(runs, ENV20, config)
    killed = [RunSpec(run.agent, run.hparams, run.seed, tmp_path / "run" / f"seed{run.seed}") for run in runs]
    real_step = train_module._step
    ticks = {"n": 0}
    longest = max(int(artefacts(run.out_dir)[1]["total_steps"].iloc[-1]) for run in runs)

    def dies_near_the_end(*args, **kwargs):
        ticks["n"] += 1
        if ticks["n"] == longest - 5:
            raise KeyboardInterrupt
        return real_step(*args, **kwargs)

    monkeypatch.setattr(train_module, "_step", dies_near_the_end)
    with pytest.raises(KeyboardInterrupt):
        train_bundle(killed, ENV20, config)
    assert (killed[0].out_dir / "checkpoint.pt").exists()
    monkeypatch.setattr(train_module, "_step", real_step)
    for run in killed:  # as Snakemake does with a failed job's outputs
        for name in ("model.pt", "train_log.parquet", "meta.json"):
            (run.out_dir / name).unlink(missing_ok=True)
    train_bundle(killed, ENV20, config)
    assert not (killed[0].out_dir / "checkpoint.pt").exists()
    for run, again in zip(runs, killed, strict=True):
        assert_same(run.out_dir, again.out_dir)


def test_a_checkpoint_of_another_bundle_is_refused(tmp_path, monkeypatch):
    config = TrainConfig(episodes=4, checkpoint_every=1)
    first = [RunSpec("qtable", {}, seed, tmp_path / f"seed{seed}") for seed in (1, 2)]
    real_step = train_module._step

    def dies_after_the_first_checkpoint(*args, **kwargs):
        if (first[0].out_dir / "checkpoint.pt").exists():
            raise KeyboardInterrupt
        return real_step(*args, **kwargs)

    monkeypatch.setattr(train_module, "_step", dies_after_the_first_checkpoint)
    with pytest.raises(KeyboardInterrupt):
        train_bundle(first, ENV20, config)
    monkeypatch.setattr(train_module, "_step", real_step)
    with pytest.raises(ArtefactError, match="another configuration or bundle; delete it"):
        train_bundle([*first, RunSpec("qtable", {}, 3, tmp_path / "seed3")], ENV20, config)


def test_runs_that_cannot_share_a_bundle_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="must share the agent and every hyperparameter but"):
        runs = [
            RunSpec("snn", {"num_steps": 5}, 1, tmp_path / "a"),
            RunSpec("snn", {"num_steps": 10}, 1, tmp_path / "b"),
        ]
        train_bundle(runs, ENV20, SHORT)
    with pytest.raises(ConfigError, match="write the same directory"):
        train_bundle([RunSpec("mlp", {}, 1, tmp_path / "a"), RunSpec("mlp", {}, 2, tmp_path / "a")], ENV20, SHORT)


def test_bundles_group_compatible_runs_in_order_and_cut_them_in_chunks():
    runs = [RunSpec("snn", {"num_steps": steps, "tau_mem": tau}, seed, Path(f"{steps}-{tau}-{seed}"))
            for steps in (5, 10) for tau in (0.01, 0.02) for seed in (1, 2, 3)]  # fmt: skip
    bundles = group_bundles(runs, 4)
    assert [len(b) for b in bundles] == [4, 2, 4, 2]
    assert [run.out_dir.name for run in bundles[1]] == ["5-0.02-2", "5-0.02-3"]
    assert bundle_key("snn", {"tau_mem": 0.01}) == bundle_key("snn", {"tau_mem": 0.04, "f_max": 20})
    assert bundle_key("snn", {}) != bundle_key("snn", {"hidden": 31})
    with pytest.raises(ConfigError, match="train.bundle=0 must be an integer >= 1"):
        group_bundles(runs, 0)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_is_refused_where_torch_sees_none():
    with pytest.raises(ConfigError, match="train.device is cuda but torch sees no CUDA device"):
        resolve_device("cuda")
    assert resolve_device("auto") == torch.device("cpu") == resolve_device("cpu")
