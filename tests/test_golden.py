"""Golden digests: each agent trained on the smoke budgets gives the committed bits, on any x86-64 CPU
with AVX2 and whatever lower capabilities the host forces underneath the pins (docs/reproducibility.md).

After an intended change of the numbers: python tests/golden/compute.py --write
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from golden.compute import DIGESTS, HPARAMS, compute

from qspirl import numerics

pytestmark = pytest.mark.golden
COMPUTE = Path(__file__).with_name("golden") / "compute.py"
#: Lower code paths a host can force underneath the pins. Without the pins, ATen's scalar kernels and
#: MKL's own dispatch change the bits (measured); numpy's loops below AVX2, MKL's SSE4.2 cap and
#: oneDNN at SSE4.1 do not on this code, and are forced to show that the pins replace them too.
FORCED = {
    "ATEN_CPU_CAPABILITY": "default",
    "MKL_CBWR": "AVX2",
    "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3",
    "ONEDNN_MAX_CPU_ISA": "SSE41",
}
#: The fastest agent whose bits the forced settings change.
SENSITIVE = "mlp"


def committed() -> dict[str, dict[str, str]]:
    """The digests in tests/golden/digests.json."""
    return json.loads(DIGESTS.read_text())["digests"]


def other_bits(agent: str) -> str:
    """What a failure says: this host's CPU and numerics beside those of the machine that wrote the digests."""
    made_with = json.loads(DIGESTS.read_text())["made_with"]
    here = numerics.report()
    return (
        f"{agent} trains other bits here ({here['cpu_model']}, {here['cpu_id']}, ATen {here['cpu_capability']} "
        f"of the host's {here['host_capability']}, pins {here['pins']}) than on the machine that wrote "
        f"{DIGESTS.name} ({made_with['cpu_model']}, ATen {made_with['cpu_capability']}, torch {made_with['torch']}, "
        f"numpy {made_with['numpy']}); docs/reproducibility.md, 'Which platforms give the same bits'"
    )


def digests_in_subprocess(environ: dict[str, str], agent: str) -> dict[str, str]:
    """The digests of ``agent`` computed by a fresh interpreter under ``environ``."""
    done = subprocess.run(
        [sys.executable, str(COMPUTE), "--agents", agent], env=environ, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout)[agent]


@pytest.mark.parametrize("agent", list(HPARAMS))
def test_trained_weights_and_qtable_match_the_committed_digests(agent):
    assert compute([agent])[agent] == committed()[agent], other_bits(agent)


def test_forced_lower_capabilities_do_not_reach_through_the_pins():
    host = numerics.without_pins()
    forced = {**host, **FORCED, "PYTHONPATH": str(Path(numerics.__file__).parents[1])}
    assert digests_in_subprocess(forced, SENSITIVE) == committed()[SENSITIVE]
    unpinned = digests_in_subprocess({**forced, numerics.OPT_OUT: "1"}, SENSITIVE)
    assert unpinned["weights"] != committed()[SENSITIVE]["weights"]  # so the pins are what holds them
