"""Running the workflow from tests: copies of the checkout, Snakemake locally or on the test cluster,
and the one smoke run that the workflow and Slurm suites share.

The smoke run (``config/smoke.yaml``, every rule and agent) is the suites' costliest step, so a test
session makes it once (the ``smoke_run`` fixture of ``conftest.py``). With the Slurm tests switched
on (``tests/slurm/cluster.sh up`` and ``QSPIRL_SLURM_TESTS=1``, as ``.ci/run`` does) it goes through
``profiles/slurm`` on the test cluster: the Slurm suite checks how its jobs were scheduled, the
workflow suite what they wrote. Otherwise it runs locally with ``--cores 2``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORKFLOW_FILES = ("Snakefile", "workflow", "config", "profiles")
SMOKE_ARGS = ("--configfile", "config/smoke.yaml")
#: Seconds the smoke run may take (101 jobs; under Slurm each waits for a status poll).
SMOKE_TIMEOUT = 1800
CLUSTER = ROOT / "tests" / "slurm" / "cluster.sh"
# The test cluster's partition (cluster.sh), and an account: Slurm takes any without accounting.
PARTITION = "qspirl"
ACCOUNT = "qspirl-test"
#: The tests poll Slurm every 5 s instead of the profile's 40 s; everything else is the profile.
POLL_SECONDS = "5"


def copy_workflow(destination: Path) -> Path:
    """The workflow and its configs, copied so that results land in ``destination``."""
    for name in WORKFLOW_FILES:
        source = ROOT / name
        (shutil.copytree if source.is_dir() else shutil.copy)(source, destination / name)
    return destination


def repo_copy(target: Path) -> Path:
    """Copy the checkout's tracked and untracked, not ignored files (no results, no venv)."""
    listing = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout.decode()
    for name in filter(None, listing.split("\0")):
        source = ROOT / name
        if source.is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / name)
    return target


def snakemake(
    cwd: Path, *args: str, timeout: int = 120, env: Mapping[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run snakemake from this interpreter's environment (or ``env``) in ``cwd``."""
    return subprocess.run(
        [sys.executable, "-m", "snakemake", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )


def slurm_skip_reason() -> str | None:
    """Why the Slurm tests cannot run here, or None when they can."""
    if os.environ.get("QSPIRL_SLURM_TESTS") != "1":
        return "opt-in: run `tests/slurm/cluster.sh up` (as root), then set QSPIRL_SLURM_TESTS=1"
    status = subprocess.run([str(CLUSTER), "status"], capture_output=True, text=True)
    if status.returncode != 0:
        return f"test cluster not up ({status.stdout.strip()}): run tests/slurm/cluster.sh up"
    return None


class SlurmHang(RuntimeError):
    """Snakemake on the cluster outlived its timeout; its jobs were cancelled."""


def snakemake_on_slurm(workdir: Path, *args: str, timeout: int) -> subprocess.CompletedProcess:
    """Run Snakemake on the test cluster in ``workdir``; on a hang, cancel its jobs and raise SlurmHang."""
    env = dict(os.environ, SBATCH_ACCOUNT=ACCOUNT, SBATCH_PARTITION=PARTITION)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    if (workdir / "src").is_dir():
        # The copy's own qspirl, not the editable install of the checkout it was copied from.
        env["PYTHONPATH"] = str(workdir / "src")
    command = [sys.executable, "-m", "snakemake", *args, "--slurm-init-seconds-before-status-checks", POLL_SECONDS]
    try:
        return subprocess.run(command, cwd=workdir, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as hung:
        output = as_text(hung.stdout) + as_text(hung.stderr)
        run = re.search(r"SLURM run ID: (\S+)", output)
        if run:
            subprocess.run(["scancel", "--name", run.group(1)], check=False)
        raise SlurmHang(f"snakemake still running after {timeout}s; output ended:\n{output[-4000:]}") from hung


def as_text(captured: bytes | str | None) -> str:
    """What a timed-out subprocess had written (bytes despite text=True)."""
    if isinstance(captured, bytes):
        return captured.decode(errors="replace")
    return captured or ""


@dataclass(frozen=True)
class SmokeRun:
    """A finished smoke run: its directory, what Snakemake printed, and whether it went through Slurm."""

    root: Path
    output: str
    slurm: bool


def run_smoke(directory: Path) -> SmokeRun:
    """The smoke pipeline in a copy under ``directory``: on the test cluster when it is up, else locally."""
    slurm = slurm_skip_reason() is None
    if slurm:
        root = repo_copy(directory / "repo")
        result = snakemake_on_slurm(root, "--profile", "profiles/slurm", *SMOKE_ARGS, timeout=SMOKE_TIMEOUT)
    else:
        root = copy_workflow(directory)
        result = snakemake(root, "--cores", "2", *SMOKE_ARGS, timeout=SMOKE_TIMEOUT)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-10000:]
    return SmokeRun(root=root, output=output, slurm=slurm)
