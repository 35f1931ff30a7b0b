"""Every test process runs on the numeric pins (docs/reproducibility.md), applied before torch is imported;
the smoke run the workflow and Slurm suites share is made once per session (tests/pipeline_runs.py)."""

import sys

import pytest

from qspirl import numerics

numerics.pin()
if "torch" in sys.modules:
    raise RuntimeError("a pytest plugin imported torch before the numeric pins: disable it with -p no:<plugin>")

from pipeline_runs import SmokeRun, run_smoke  # noqa: E402  (imports no torch; after the pins all the same)


@pytest.fixture
def one_thread():
    """Run on one torch thread: the per-step work is small and threads only contend (restored afterwards)."""
    import torch  # here, not above: the pins come first

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory) -> SmokeRun:
    """``config/smoke.yaml`` end to end, once per session: through Slurm when its tests are on, else locally."""
    return run_smoke(tmp_path_factory.mktemp("smoke"))
