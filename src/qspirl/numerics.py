"""The numeric pins: one code path through MKL, ATen, oneDNN and numpy on every x86-64 CPU with AVX2.

Torch's CPU kernels and MKL pick their instructions at run time from the CPU they find, and float
sums taken in another order differ in the last bits, which hundreds of training episodes turn into
another policy. Set before torch (and numpy) is first imported, these variables make every CPU with
AVX2 take the same path, so the same lock gives the same bits (docs/reproducibility.md: each pin,
why, and its measured cost). Light: no torch or numpy at module level, so it can run first.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import sys
from collections.abc import MutableMapping
from typing import Any

log = logging.getLogger(__name__)

#: The environment each pinned process runs under (docs/reproducibility.md, "The pins").
ENV_PINS: dict[str, str] = {
    "MKL_CBWR": "COMPATIBLE",  # MKL's one reproducible branch that it honours on AMD CPUs too (SSE2)
    "ATEN_CPU_CAPABILITY": "avx2",  # ATen's vectorised kernels: the AVX2 build, also on AVX-512 CPUs
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # oneDNN's kernels, should an op reach them
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",  # numpy's loops: none above AVX2
}
#: Variables that would undo a pin from underneath; a pinned process runs without them.
ENV_CLEARED: tuple[str, ...] = ("NPY_ENABLE_CPU_FEATURES",)
#: torch's intra-op threads in every pinned process: MKL and ATen split sums by thread count.
THREADS = 1
#: Set to 1 to run on the CPU's native choices (faster on some CPUs, bits not reproducible).
OPT_OUT = "QSPIRL_NATIVE_NUMERICS"
#: The modules whose first import reads the pinned variables.
READERS: tuple[str, ...] = ("torch", "numpy")
#: Where the pins keep the user settings they replaced (JSON), so that child processes record them too.
REPLACED = "QSPIRL_NUMERICS_REPLACED"

#: The readers this process had imported when it applied the pins (numpy's pin then misses it; torch's
#: MKL and ATen read theirs at the first operation, so theirs still hold).
_late: list[str] = []


def native(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether the user opted out of the pins with ``QSPIRL_NATIVE_NUMERICS=1``."""
    return environ.get(OPT_OUT, "").strip().lower() in {"1", "true", "yes"}


def in_force(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether ``environ`` already holds every pin and none of the variables that would undo one."""
    pinned = all(environ.get(name) == value for name, value in ENV_PINS.items())
    return pinned and not any(name in environ for name in ENV_CLEARED)


def pin(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """Apply the pins to ``environ`` (unless opted out) and return the user settings they replaced.

    A pin wins over an explicit setting; each one replaced is logged and recorded in provenance.
    Call it before torch or numpy is imported: they read these variables once.
    """
    if native(environ) or in_force(environ):
        return {}
    replaced = {name: environ[name] for name, value in ENV_PINS.items() if environ.get(name, value) != value}
    replaced.update({name: environ[name] for name in ENV_CLEARED if name in environ})
    for name, value in replaced.items():
        log.warning("numeric pin: %s=%s replaced by %s", name, value, ENV_PINS.get(name, "(unset)"))
    for name in ENV_CLEARED:
        environ.pop(name, None)
    environ.update(ENV_PINS)
    if replaced:
        environ[REPLACED] = json.dumps({**replaced_settings(environ), **replaced}, sort_keys=True)
    if environ is os.environ:
        _late.extend(module for module in READERS if module in sys.modules)
        if _late:
            log.info("numeric pins applied after %s was imported", ", ".join(_late))
    return replaced


def replaced_settings(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """The user settings that the pins replaced, in this process or in the one that started it."""
    return json.loads(environ.get(REPLACED, "{}"))


def without_pins(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """A copy of ``environ`` without the pins, their record and the opt-out: a host's own environment."""
    return {key: value for key, value in environ.items() if key not in (*ENV_PINS, REPLACED, OPT_OUT)}


def pin_threads(requested: int = THREADS) -> int:
    """Set torch's intra-op threads: the pinned count, or ``requested`` where the pins are off."""
    import torch

    threads = requested if native() else THREADS
    torch.set_num_threads(threads)
    return threads


def cpuinfo_field(name: str) -> str | None:
    """The first core's ``name`` field in /proc/cpuinfo (``model name``, ``cpu MHz``), None where there is none."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                key, _, value = line.partition(":")
                if key.strip() == name:
                    return value.strip()
    except OSError:
        pass
    return None


def core_ghz() -> float | None:
    """The first core's clock in /proc/cpuinfo, GHz (nominal under a hypervisor; boost may run above it)."""
    mhz = cpuinfo_field("cpu MHz")
    try:
        return float(mhz) / 1000 if mhz else None
    except ValueError:
        return None


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else what ``platform`` says."""
    return cpuinfo_field("model name") or platform.processor() or platform.machine()


#: The CPU flags each of ATen's capabilities needs, best first (ATen's ``compute_cpu_capability``).
ATEN_NEEDS: tuple[tuple[str, frozenset[str]], ...] = (
    ("AVX512", frozenset({"avx512vl", "avx512bw", "avx512dq", "fma"})),
    ("AVX2", frozenset({"avx2", "fma"})),
)


def cpu_id() -> str | None:
    """Vendor, family, model and stepping from /proc/cpuinfo: a hypervisor's bare ``AMD EPYC`` names no generation."""
    fields = [cpuinfo_field(name) for name in ("vendor_id", "cpu family", "model", "stepping")]
    if None in fields:
        return None
    vendor, family, model, stepping = fields
    return f"{vendor} family {family} model {model} stepping {stepping}"


def host_capability() -> str | None:
    """The capability ATen would dispatch to on this CPU without the pins, read from its flags."""
    flags = cpuinfo_field("flags")
    if flags is None:
        return None
    present = set(flags.split())
    return next((name for name, needs in ATEN_NEEDS if needs <= present), "DEFAULT")


def cpu_capability() -> str | None:
    """The instruction set ATen dispatches to (``AVX2``, ``DEFAULT``…), if this process imported torch."""
    torch = sys.modules.get("torch")
    if torch is None:
        return None
    return torch.backends.cpu.get_cpu_capability()


def report() -> dict[str, Any]:
    """The numerics in force, for provenance: pinned or native, the pins, what they replaced, the CPU."""
    torch = sys.modules.get("torch")
    return {
        "pinned": not native(),
        "pins": {name: os.environ.get(name) for name in ENV_PINS},
        "replaced": replaced_settings(),
        "imported_before_pins": list(_late),
        "torch_threads": torch.get_num_threads() if torch is not None else None,
        "cpu_model": cpu_model(),
        "cpu_id": cpu_id(),
        "cpu_capability": cpu_capability(),
        "host_capability": host_capability(),
    }
