"""Every test process runs on the numeric pins (docs/reproducibility.md), applied before torch is imported."""

import sys

from qspirl import numerics

numerics.pin()
if "torch" in sys.modules:
    raise RuntimeError("a pytest plugin imported torch before the numeric pins: disable it with -p no:<plugin>")
