"""An interrupted pipeline resumes to the same bits.

The smoke config with one agent (the QSNN), trained long enough (40 episodes, a checkpoint every
5) that a kill lands between checkpoints, and the hardware on noiseless Aer, whose noisy
evaluation (the smoke config's sample of states) takes seconds. ``snakemake`` is killed as a
person or a scheduler would (SIGTERM to its process group, SIGKILL a few seconds later) during a
training job and during the noisy evaluation, and once with SIGKILL alone, after which Snakemake's
lock remains and ``snakemake --unlock`` lifts it; the same command run again must finish, and every
Parquet table and every Q-table must equal an uninterrupted run's, bit for bit. Columns that hold
wall-clock times (``wall_time``, ``seconds``) or the simulator's random job ids (``job_id``,
``job_ids``) differ between any two runs and are left out; so is each ``.npz``'s provenance
(``meta``, which holds its time of writing).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from pipeline_runs import copy_workflow, snakemake

from qspirl.artefacts import read_parquet

OVERLAY = {
    "agents": ["qsnn"],
    "figures": {"trajectory_agent": "qsnn"},
    "train": {"episodes": 40, "checkpoint_every": 5},
    "hardware": {"backend": "aer"},
}
COMMAND = ("--cores", "2", "--configfile", "config/smoke.yaml", "interrupt.yaml")
#: Wall-clock times and random job ids: different in any two runs.
VOLATILE = ["wall_time", "seconds", "job_id", "job_ids"]
RUNS = "results/runs/20/qsnn"
NOISY_LOG = "results/logs/hardware/aer/noisy_eval.log"
#: Seconds between SIGTERM and SIGKILL.
GRACE = 3.0

pytestmark = pytest.mark.workflow


def workflow_copy(root: Path) -> Path:
    """The workflow in ``root`` with the overlay beside it."""
    copy_workflow(root)
    (root / "interrupt.yaml").write_text(yaml.safe_dump(OVERLAY))
    return root


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted run."""
    root = workflow_copy(tmp_path_factory.mktemp("reference"))
    result = snakemake(root, *COMMAND, timeout=900)
    assert result.returncode == 0, result.stdout[-5000:] + result.stderr[-5000:]
    return root


def interrupt(root: Path, running: Callable[[], bool], graceful: bool = True, timeout: float = 600) -> str:
    """Start the command in ``root``, wait until ``running()``, then SIGTERM its process group and SIGKILL it.

    Not ``graceful``: SIGKILL at once, as an out-of-memory killer or a power cut would.
    """
    with open(root / "interrupted.log", "w") as log:
        process = subprocess.Popen([sys.executable, "-m", "snakemake", *COMMAND], cwd=root, stdout=log,
                                   stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
        deadline = time.monotonic() + timeout
        while not running():
            assert process.poll() is None, "the pipeline ended before it could be interrupted"
            assert time.monotonic() < deadline, "the awaited job did not start"
            time.sleep(0.02)
        if graceful:
            os.killpg(process.pid, signal.SIGTERM)
            time.sleep(GRACE)
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:  # everything had already stopped
            pass
        process.wait()
    return (root / "interrupted.log").read_text()


def artefacts(root: Path) -> list[Path]:
    """Every Parquet table and ``.npz`` array file under results/, relative to ``root``."""
    found = (root / "results").rglob("*")
    return sorted(path.relative_to(root) for path in found if path.suffix in {".parquet", ".npz"})


def assert_same_bits(run: Path, reference: Path) -> None:
    """Every Parquet table and every Q-table of ``run`` equals the reference's (volatile columns aside)."""
    names = artefacts(reference)
    assert artefacts(run) == names and len(names) > 10
    for name in names:
        if name.suffix == ".parquet":
            ours, theirs = (read_parquet(root / name) for root in (run, reference))
            ours, theirs = (frame.drop(columns=[c for c in VOLATILE if c in frame]) for frame in (ours, theirs))
            pd.testing.assert_frame_equal(ours, theirs, check_exact=True, obj=str(name))
        else:
            with np.load(run / name) as ours, np.load(reference / name) as theirs:
                assert sorted(ours.files) == sorted(theirs.files), name
                for key in (key for key in ours.files if key != "meta"):
                    assert ours[key].dtype == theirs[key].dtype and ours[key].tobytes() == theirs[key].tobytes(), (
                        name, key)  # fmt: skip


def test_killed_during_training_resumes_from_the_checkpoint_to_the_same_bits(reference, tmp_path):
    root = workflow_copy(tmp_path)
    runs = root / RUNS

    def training() -> bool:
        return any(runs.glob("*/seed1/checkpoint.pt"))

    interrupt(root, training)
    checkpoints = list(runs.glob("*/seed1/checkpoint.pt"))
    assert checkpoints and not (checkpoints[0].parent / "model.pt").exists(), "the kill missed the training job"
    result = snakemake(root, *COMMAND, timeout=900)
    assert result.returncode == 0, result.stdout[-5000:] + result.stderr[-5000:]
    assert any("resumed" in log.read_text() for log in (root / "results/logs/train/20/qsnn").glob("bundle*.log"))
    assert not list(runs.glob("*/seed1/checkpoint.pt"))
    assert_same_bits(root, reference)


@pytest.mark.parametrize("graceful", [True, False], ids=["sigterm-then-sigkill", "sigkill"])
def test_killed_during_the_noisy_evaluation_reruns_it_to_the_same_bits(reference, tmp_path, graceful):
    root = tmp_path / "workflow"
    shutil.copytree(reference, root, symlinks=True)
    noisy = [root / "results/tables/noisy_eval_aer.parquet", *(root / "results/hardware/aer").glob("noisy_*")]
    for path in [*noisy, root / NOISY_LOG]:
        path.unlink()
    interrupt(root, (root / NOISY_LOG).exists, graceful)
    assert not (root / "results/paper/noisy_eval_aer.tex").exists(), "the kill missed the noisy evaluation"
    if not graceful:  # Snakemake's lock outlived it: the rerun says so, and --unlock lifts it
        result = snakemake(root, *COMMAND)
        assert result.returncode != 0
        assert "the remaining lock was likely caused by a kill signal" in result.stdout + result.stderr
        assert snakemake(root, "--unlock", *COMMAND).returncode == 0
    result = snakemake(root, *COMMAND, timeout=900)
    assert result.returncode == 0, result.stdout[-5000:] + result.stderr[-5000:]
    assert "noisy_eval" in result.stdout + result.stderr
    assert_same_bits(root, reference)
