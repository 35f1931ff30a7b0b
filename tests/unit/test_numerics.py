"""The numeric pins: applied over the user's settings (and recorded), idempotent, opted out by one variable."""

import json
import logging
import subprocess
import sys

import pytest
import torch

from qspirl import numerics
from qspirl.artefacts import provenance


def test_pins_replace_user_settings_and_say_so(caplog):
    environ = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE", "NPY_ENABLE_CPU_FEATURES": "SSE42", "X": "1"}
    with caplog.at_level(logging.WARNING, logger="qspirl.numerics"):
        replaced = numerics.pin(environ)
    assert replaced == {"ATEN_CPU_CAPABILITY": "default", "NPY_ENABLE_CPU_FEATURES": "SSE42"}
    assert environ == {**numerics.ENV_PINS, "X": "1", numerics.REPLACED: json.dumps(replaced, sort_keys=True)}
    assert numerics.replaced_settings(environ) == replaced  # a child process started with it records them too
    assert "numeric pin: ATEN_CPU_CAPABILITY=default replaced by avx2" in caplog.text
    assert numerics.pin(environ) == {} and numerics.in_force(environ)


@pytest.mark.parametrize("value", ["1", "true", "YES"])
def test_native_numerics_opt_out_leaves_the_environment_alone(value):
    environ = {numerics.OPT_OUT: value, "ATEN_CPU_CAPABILITY": "default"}
    assert numerics.pin(environ) == {} and environ == {numerics.OPT_OUT: value, "ATEN_CPU_CAPABILITY": "default"}
    assert numerics.native(environ) and not numerics.native({numerics.OPT_OUT: "0"})


def test_this_test_process_runs_pinned_on_one_thread():
    assert numerics.in_force() and not numerics.native()
    assert numerics.pin_threads(4) == 1 and torch.get_num_threads() == 1


def test_provenance_records_the_pins_the_cpu_and_its_capability():
    block = provenance()["numerics"]
    assert block["pinned"] and block["pins"] == numerics.ENV_PINS and block["torch_threads"] == 1
    assert block["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert block["host_capability"] == numerics.host_capability() and block["cpu_id"] == numerics.cpu_id()
    assert block["cpu_model"] and isinstance(block["replaced"], dict) and block["imported_before_pins"] == []


def test_the_cpu_capability_is_none_before_torch_is_imported(monkeypatch):
    monkeypatch.delitem(sys.modules, "torch")
    assert numerics.cpu_capability() is None


@pytest.mark.parametrize(
    ("flags", "capability"),
    [
        ("sse4_2 avx avx2 fma avx512f avx512dq avx512bw avx512vl", "AVX512"),
        ("avx2 fma avx512f", "AVX2"),  # AVX-512 Foundation alone is not enough for ATen's AVX-512 build
        ("avx avx2 fma", "AVX2"),
        ("avx avx2", "DEFAULT"),  # ATen's AVX2 build needs FMA too
    ],
)
def test_the_host_capability_is_read_from_the_cpu_flags(monkeypatch, flags, capability):
    monkeypatch.setattr(numerics, "cpuinfo_field", lambda name: flags if name == "flags" else None)
    assert numerics.host_capability() == capability and numerics.cpu_id() is None


def test_the_host_capability_is_what_torch_picks_here_without_the_pins():
    """torch's own dispatch in an unpinned process is the reference for our reading of /proc/cpuinfo."""
    environ = {**numerics.without_pins(), numerics.OPT_OUT: "1"}
    code = "import torch; print(torch.backends.cpu.get_cpu_capability())"
    picked = subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, check=True)
    assert picked.stdout.strip() == numerics.host_capability()
