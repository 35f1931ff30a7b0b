"""The numeric pins: applied over the user's settings (and recorded), idempotent, opted out by one variable."""

import json
import logging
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
    assert block["cpu_model"] and isinstance(block["replaced"], dict) and block["imported_before_pins"] == []


def test_the_cpu_capability_is_none_before_torch_is_imported(monkeypatch):
    monkeypatch.delitem(sys.modules, "torch")
    assert numerics.cpu_capability() is None
