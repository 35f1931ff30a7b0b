"""Every test process runs on the numeric pins (docs/reproducibility.md), applied before torch is imported."""

import sys

import pytest

from qspirl import numerics

numerics.pin()
if "torch" in sys.modules:
    raise RuntimeError("a pytest plugin imported torch before the numeric pins: disable it with -p no:<plugin>")


@pytest.fixture
def one_thread():
    """Run on one torch thread: the per-step work is small and threads only contend (restored afterwards)."""
    import torch  # here, not above: the pins come first

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
