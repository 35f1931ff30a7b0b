"""Nothing lost, nothing stale, in the library: the hardware backend checks done when the
workflow is planned, the digest of the library code a job executes, durable writes, and readers
whose errors name the corrupt or foreign artefact and the rule that rebuilds it.
"""

from __future__ import annotations

import os
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import torch

from qspirl import artefacts
from qspirl.artefacts import atomic_path, parquet_meta, read_json, read_parquet, rebuild_hint, write_parquet
from qspirl.env.grid import EnvConfig
from qspirl.errors import ArtefactError, ConfigError, CredentialsError
from qspirl.hardware.backend_names import (
    check_backend,
    check_credentials,
    fake_backend_names,
    hardware_for,
    is_local_backend,
)
from qspirl.pipeline.provenance import code_digest, imported_modules, module_closure, package_dir, script_digest
from qspirl.training.config import TrainConfig
from qspirl.training.conversion import build_qtable, load_model
from qspirl.training.qtable import TABLE_SHAPE, load_qtable
from qspirl.training.trainer import train

ROOT = Path(__file__).resolve().parents[3]
RUN = "results/runs/20/qsnn/fmax100-T5-dt0.1-tm0.04-ts0.01/seed1"


# ----------------------------------------------------------------------------------------------
# Hardware backends: names and credentials, checked when the workflow is planned
# ----------------------------------------------------------------------------------------------


def test_backend_names_fake_devices_against_the_provider_and_ibm_ones_by_form():
    names = fake_backend_names()
    assert "fake_fez" in names and "fake_torino" in names and len(names) > 50
    for backend in ("none", "aer", "fake_fez", "fake_manila", "ibm_fez", "ibm_torino"):
        check_backend(backend)
    with pytest.raises(ConfigError, match=r"'fake_nowhere' is not a fake device .* did you mean"):
        check_backend("fake_nowhere")
    with pytest.raises(ConfigError, match=r"'fakefez' is unknown; choose a fake device .* ibm_<name>"):
        check_backend("fakefez")
    with pytest.raises(ConfigError, match="'ibm_Fez' is unknown"):
        check_backend("ibm_Fez")
    assert is_local_backend("aer") and is_local_backend("fake_manila") and not is_local_backend("ibm_fez")


def test_fake_device_names_equal_the_providers_own():
    from qiskit_ibm_runtime.fake_provider import FakeProviderForBackendV2

    with pytest.warns(UserWarning):  # one fake device warns that its properties are not typical
        provided = {backend.name for backend in FakeProviderForBackendV2().backends()}
    assert set(fake_backend_names()) == provided


def test_an_ibm_backend_needs_its_token_when_planned():
    hardware = {"backend": "fake_fez", "shots": 128, "seed": 2000}
    assert hardware_for(hardware, "aer", environ={}) == {"backend": "aer", "seed": 2000, "shots": 128}
    with pytest.raises(CredentialsError, match="'ibm_fez', an IBM Quantum backend, but QISKIT_IBM_TOKEN is not set"):
        hardware_for(hardware, "ibm_fez", environ={"QISKIT_IBM_INSTANCE": "crn:x"})
    check_credentials("ibm_fez", environ={"QISKIT_IBM_TOKEN": "secret"})
    check_credentials("fake_fez", environ={})
    with pytest.raises(ConfigError, match="fake_nowhere"):
        hardware_for(hardware, "fake_nowhere", environ={})


# ----------------------------------------------------------------------------------------------
# The digest of the library code a job executes
# ----------------------------------------------------------------------------------------------


def scratch_package(tmp_path: Path) -> Path:
    """A copy of the installed qspirl package's sources."""
    copy = tmp_path / "qspirl"
    for path in [*package_dir().rglob("*.py"), *(package_dir() / "data").iterdir()]:
        target = copy / path.relative_to(package_dir())
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(path.read_bytes())
    return copy


def test_imports_are_read_from_the_syntax_tree():
    source = textwrap.dedent("""
        import os
        import qspirl.env
        from qspirl.evaluation.metrics import summarize
        from .env import state as codec
        from .agents.networks import QSNN
        def later():
            from qspirl import hardware
    """)
    assert imported_modules(source, "qspirl") == {
        "qspirl.env", "qspirl.evaluation.metrics", "qspirl.evaluation.metrics.summarize", "qspirl.env.state",
        "qspirl.agents.networks", "qspirl.agents.networks.QSNN", "qspirl", "qspirl.hardware",
    }  # fmt: skip
    assert imported_modules("from . import x\nimport numpy", None) == set()


def test_the_closure_follows_the_real_import_graph():
    closure = set(module_closure(["qspirl.training.trainer"], package_dir()))
    assert {
        "qspirl",
        "qspirl.training.trainer",
        "qspirl.agents.networks",
        "qspirl.env",
        "qspirl.agents.vqc",
        "qspirl.agents.encoding",
    } <= closure
    assert not {"qspirl.evaluation.metrics", "qspirl.evaluation.evaluate", "qspirl.hardware"} & closure
    evaluation = set(module_closure(["qspirl.evaluation.evaluate"], package_dir()))
    assert "qspirl.evaluation.metrics" in evaluation and "qspirl.training.trainer" not in evaluation


def test_a_function_body_changes_the_digest_of_its_importers_only(tmp_path):
    package = scratch_package(tmp_path)
    scripts = ROOT / "workflow" / "scripts"
    before = {name: script_digest(scripts / name, package) for name in ("train.py", "play.py", "aggregate.py")}
    assert before == {name: script_digest(scripts / name) for name in before}  # the copy is the installed code
    metrics = package / "evaluation" / "metrics.py"
    source = metrics.read_text()
    metrics.write_text(source + "\n# a comment and a blank line change nothing\n\n")
    assert {name: script_digest(scripts / name, package) for name in before} == before
    metrics.write_text(source.replace("def summarize(", "def _unused() -> None:\n    return None\n\n\ndef summarize("))
    after = {name: script_digest(scripts / name, package) for name in before}
    assert after["train.py"] == before["train.py"]
    assert after["play.py"] != before["play.py"] and after["aggregate.py"] != before["aggregate.py"]


def test_package_data_counts_for_the_module_that_reads_it(tmp_path):
    package = scratch_package(tmp_path)
    before = code_digest(["qspirl.report.paper_results"], package), code_digest(["qspirl.training.trainer"], package)
    csv = package / "data" / "paper_results.csv"
    csv.write_text(csv.read_text() + "\n")
    assert (
        code_digest(["qspirl.report.paper_results"], package) != before[0]
        and code_digest(["qspirl.training.trainer"], package) == before[1]
    )


# ----------------------------------------------------------------------------------------------
# Provenance: the torch build (whichever build pip found, CPU or CUDA)
# ----------------------------------------------------------------------------------------------


def test_provenance_records_the_torch_build_that_is_imported():
    block = artefacts.provenance()
    assert block["torch"]["version"] == torch.__version__ and block["torch"]["cuda"] == torch.version.cuda
    cuda, hip = torch.version.cuda, torch.version.hip
    assert block["torch"]["build"] == (f"CUDA {cuda}" if cuda else f"ROCm {hip}" if hip else "CPU")
    # The distribution's version may lack the local tag (PyPI's CUDA wheels): the build says which.
    assert torch.__version__.split("+")[0] == block["versions"]["torch"].split("+")[0]


def test_the_torch_build_is_read_from_its_file_without_importing_torch(monkeypatch):
    imported = artefacts.torch_build()
    monkeypatch.delitem(sys.modules, "torch.version")
    assert artefacts.torch_build() == imported


@pytest.mark.parametrize(
    "source,build",
    [("__version__ = '2.13.0+cpu'\ncuda: Optional[str] = None\nhip: Optional[str] = None\n",
      {"version": "2.13.0+cpu", "cuda": None, "hip": None, "build": "CPU"}),
     ("__version__ = '2.13.0+cu130'\ndebug = False\ncuda: Optional[str] = '13.0'\nhip: Optional[str] = None\n",
      {"version": "2.13.0+cu130", "cuda": "13.0", "hip": None, "build": "CUDA 13.0"})],
)  # fmt: skip
def test_either_torch_build_is_recorded_and_announced(tmp_path, monkeypatch, source, build):
    (tmp_path / "torch").mkdir()
    (tmp_path / "torch" / "version.py").write_text("from typing import Optional\n" + source)
    monkeypatch.delitem(sys.modules, "torch.version")
    monkeypatch.setattr(artefacts.metadata, "distribution", lambda name: SimpleNamespace(locate_file=tmp_path.joinpath))
    assert artefacts.torch_build() == build
    notice = artefacts.torch_notice(build)
    assert "\n" not in notice and notice.startswith(f"notice: torch {build['version']}, the {build['build']} build")
    assert ("no CPU build on offer" in notice) == (build["cuda"] is not None)


# ----------------------------------------------------------------------------------------------
# Durable writes
# ----------------------------------------------------------------------------------------------


def test_atomic_writes_fsync_the_file_then_the_directory(tmp_path, monkeypatch):
    synced: list[str] = []
    real_fsync, real_open = os.fsync, os.open
    opened: dict[int, str] = {}

    def recording_open(path, flags, *args, **kwargs):
        fd = real_open(path, flags, *args, **kwargs)
        opened[fd] = os.fspath(path)
        return fd

    def recording_fsync(fd):
        synced.append(opened.get(fd, "?"))
        real_fsync(fd)

    monkeypatch.setattr(artefacts.os, "open", recording_open)
    monkeypatch.setattr(artefacts.os, "fsync", recording_fsync)
    target = tmp_path / "out" / "table.txt"
    with atomic_path(target) as tmp:
        tmp.write_text("data")
        temporary = str(tmp)
    assert synced == [temporary, str(target.parent)] and target.read_text() == "data"


def test_a_failed_write_leaves_neither_a_file_nor_a_temporary(tmp_path):
    target = tmp_path / "table.txt"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------------------------
# Corrupt and foreign artefacts: named, with the rule that rebuilds them
# ----------------------------------------------------------------------------------------------


def test_the_hint_names_the_rule_of_every_pipeline_artefact():
    rules = {
        f"{RUN}/model.pt": "train", f"{RUN}/train_log.parquet": "train", f"{RUN}/qtable.npz": "run_qtable",
        f"{RUN}/val_episodes.parquet": "validate", "results/selected/20/qsnn.json": "select",
        "results/qtables/20/qsnn.npz": "qtable", "results/qtables/20/qsnn/seed2.npz": "seed_qtable",
        "results/eval/20/qsnn.parquet": "evaluate", "results/eval/20/qsnn/seed2.parquet": "evaluate_seed",
        "results/tables/main_results.parquet": "aggregate", "results/tables/seed_summary.parquet": "seed_summary",
        "results/tables/agent_comparison.parquet": "compare_agents", "results/tables/vs_paper.parquet": "versus_paper",
        "results/tables/paper_claims.parquet": "paper_claims", "results/tables/noisy_eval_aer.parquet": "noisy_eval",
        "results/hardware/fake_fez/metrics.json": "hardware", "results/hardware/aer/noisy_qtables.npz": "noisy_eval",
    }  # fmt: skip
    for path, rule in rules.items():
        assert f"the `{rule}` rule: snakemake --cores 2 --force {path} " in rebuild_hint(f"/tmp/x/{path}"), path
    assert "snakemake --cores 2 results/eval/20/qsnn.parquet " in rebuild_hint("results/eval/20/qsnn.parquet", True)
    assert rebuild_hint("runs/q.npz") == "rerun the command that wrote it (it overwrites it)"


def test_a_truncated_parquet_file_is_named_with_its_rule(tmp_path):
    path = tmp_path / "results/eval/20/qsnn.parquet"
    write_parquet(path, pd.DataFrame({"seed": range(100)}), {})
    path.write_bytes(path.read_bytes()[:-200])
    for read in (read_parquet, parquet_meta):
        with pytest.raises(ArtefactError, match=rf"{path} is not a readable Parquet file .* the `evaluate` rule"):
            read(path)
    with pytest.raises(ArtefactError, match=r"main_results.parquet is missing: build it with the `aggregate` rule"):
        parquet_meta(tmp_path / "results/tables/main_results.parquet")
    with pytest.raises(ArtefactError, match=r"qsnn.json is missing: build it with the `select` rule"):
        read_json(tmp_path / "results/selected/20/qsnn.json")


@pytest.mark.parametrize(
    ("array", "message"),
    [(np.zeros((2560, 4)), r"shape \(2560, 4\), expected \(2560, 5\)"), (np.full(TABLE_SHAPE, np.nan), "NaN")],
)
def test_a_qtable_of_the_wrong_shape_or_with_nan_is_named_with_its_rule(tmp_path, array, message):
    path = tmp_path / "results/qtables/20/mlp.npz"
    path.parent.mkdir(parents=True)
    np.savez(path, q=array, meta=np.array("{}"))
    with pytest.raises(ArtefactError, match=rf"mlp.npz: Q-table .*{message}.*the `qtable` rule: snakemake"):
        load_qtable(path)


def test_a_model_of_another_agent_is_refused(tmp_path):
    torch.set_num_threads(1)
    model = train("qtable", {}, EnvConfig.for_size(20), TrainConfig(episodes=2), 1, tmp_path / "trained")
    path = tmp_path / RUN / "model.pt"
    path.parent.mkdir(parents=True)
    path.write_bytes(model.read_bytes())
    with pytest.raises(ArtefactError, match=r"holds a qtable model where a qsnn model belongs: .* `train` rule"):
        build_qtable(path, 0)
    with pytest.raises(ArtefactError, match="holds a qtable model where a mlp model belongs"):
        load_model(model, agent="mlp")
    assert load_model(model)["agent"] == "qtable"  # off the pipeline's layout, no agent is implied
    path.write_bytes(model.read_bytes()[:100])
    with pytest.raises(ArtefactError, match=r"is not a readable model .* `train` rule"):
        load_model(path)


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_artefacts_get_the_ordinary_mode_of_the_umask(tmp_path, umask, mode):
    previous = os.umask(umask)
    try:
        written = artefacts.write_json(tmp_path / "a.json", {"x": 1})
        table = write_parquet(tmp_path / "t.parquet", pd.DataFrame({"seed": [1]}), {})
    finally:
        os.umask(previous)
    assert (written.stat().st_mode & 0o777, table.stat().st_mode & 0o777) == (mode, mode)


def test_a_reader_given_a_file_of_another_kind_names_it_and_the_command_that_wants_it(tmp_path):
    torch.set_num_threads(1)
    model = train("qtable", {}, EnvConfig.for_size(20), TrainConfig(episodes=2), 1, tmp_path / "trained")
    table = tmp_path / "q.npz"
    np.savez(table, q=np.zeros(TABLE_SHAPE), meta=np.array("{}"))
    with pytest.raises(ArtefactError, match=r"is not a Q-table \(.npz\): it is a trained model .*`qspirl qtable MODEL"):
        load_qtable(model)
    with pytest.raises(ArtefactError, match=r"is not a trained model .*: it is a Q-table .*`qspirl evaluate TABLE`"):
        load_model(table)
    with pytest.raises(ArtefactError, match=r"it is a Parquet table") as refused:
        load_qtable(model.parent / "train_log.parquet")
    assert "delete" not in str(refused.value)
    with pytest.raises(ArtefactError, match=r"is not a Parquet table: it is a Q-table"):
        read_parquet(table)
    with pytest.raises(ArtefactError, match=r"is not a JSON file: it is a Parquet table"):
        read_json(model.parent / "train_log.parquet")
    assert read_json(model.parent / "meta.json") and len(read_parquet(model.parent / "train_log.parquet")) == 2
    assert model.exists() and table.exists()
