"""Which ``hardware.backend`` names a config may give, checked when the workflow is planned (docs/reliability.md).

``none`` (skip), ``aer`` (noiseless), a fake device of qiskit-ibm-runtime's fake provider, or an IBM
Quantum backend ``ibm_<name>`` with its token in the environment. Light on purpose: no Qiskit import,
so the planner (the Snakefile, :mod:`qspirl.pipeline.validation`) checks names without it.
"""

from __future__ import annotations

import difflib
import functools
import importlib.util
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..constants import NOISELESS_BACKEND
from ..errors import ConfigError, CredentialsError

#: How IBM Quantum backends are named (ibm_fez, ibm_torino, …); their names are checked by form only.
IBM_BACKEND = re.compile(r"ibm_[a-z]+")


#: The environment variables that hold the IBM Quantum credentials.
TOKEN_VAR: str = "QISKIT_IBM_TOKEN"


INSTANCE_VAR: str = "QISKIT_IBM_INSTANCE"


def noisy_eval_enabled(hardware: Mapping[str, Any]) -> bool:
    """Whether the noisy Q-table evaluation runs: ``hardware.noisy_eval``, or if null, on local backends only.

    Null means off on an IBM backend: its 2560 circuits at 1024 shots would take ~15 min of QPU time.
    """
    backend = hardware.get("backend", "none")
    if backend == "none":
        return False
    choice = hardware.get("noisy_eval")
    return is_local_backend(backend) if choice is None else bool(choice)


@functools.lru_cache(maxsize=1)
def fake_backend_names() -> tuple[str, ...]:
    """The fake devices of qiskit-ibm-runtime's fake provider (``fake_fez``, ``fake_manila``, …), sorted.

    Read from the installed package's files without importing it (qiskit takes seconds to import and
    planning stays light): each fake device ``fake_<name>`` is ``fake_provider/backends/<name>/fake_<name>.py``.
    """
    spec = importlib.util.find_spec("qiskit_ibm_runtime")
    if spec is None or not spec.submodule_search_locations:
        return ()
    root = Path(next(iter(spec.submodule_search_locations))) / "fake_provider" / "backends"
    return tuple(sorted({path.stem for path in root.glob("*/fake_*.py") if path.stem == f"fake_{path.parent.name}"}))


def is_local_backend(backend: str) -> bool:
    """True for the backends simulated on this machine: noiseless Aer and the fake devices."""
    return backend == NOISELESS_BACKEND or backend in fake_backend_names()


def check_backend(backend: str) -> None:
    """``none``, ``aer``, a fake device of the fake provider, or an IBM name (``ibm_…``); else a ConfigError."""
    if backend in ("none", NOISELESS_BACKEND) or IBM_BACKEND.fullmatch(backend) or backend in fake_backend_names():
        return
    if backend.startswith("fake_"):
        close = difflib.get_close_matches(backend, fake_backend_names(), n=3) or ["fake_fez"]
        raise ConfigError(
            f"hardware.backend={backend!r} is not a fake device of qiskit-ibm-runtime's fake provider; did you "
            f"mean {', '.join(close)}? (all {len(fake_backend_names())}: {', '.join(fake_backend_names())})"
        )
    raise ConfigError(
        f"hardware.backend={backend!r} is unknown; choose a fake device (e.g. fake_fez, simulated here), "
        f"{NOISELESS_BACKEND} (noiseless), an IBM Quantum backend named ibm_<name> (e.g. ibm_fez), or none (skip)"
    )


def check_credentials(backend: str, environ: Mapping[str, str] = os.environ) -> None:
    """An IBM backend needs its token in the environment: a CredentialsError naming the variables if not."""
    if IBM_BACKEND.fullmatch(backend) and not environ.get(TOKEN_VAR):
        raise CredentialsError(
            f"hardware.backend is {backend!r}, an IBM Quantum backend, but {TOKEN_VAR} is not set: "
            f"export {TOKEN_VAR}=<your IBM Quantum API key> and {INSTANCE_VAR}=<your instance CRN or name>, "
            f"or set hardware.backend to fake_fez or {NOISELESS_BACKEND} (local) or none (skip)"
        )


def hardware_for(hardware: Mapping[str, Any], backend: str, environ: Mapping[str, str] = os.environ) -> dict[str, Any]:
    """The ``hardware`` section for a run on ``backend``, key-sorted; refused for a bad name or missing token.

    The hardware rules take it as a param, so the refusal comes while the DAG is built: before any
    job starts and before Snakemake removes any output.
    """
    check_backend(backend)
    check_credentials(backend, environ)
    return dict(sorted({**hardware, "backend": backend}.items()))
