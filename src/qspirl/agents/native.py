"""Building the native CPU kernels (``csrc/``): compiled on first use with the C compiler, cached.

Each library (:mod:`qspirl.agents.vqc_native`, :mod:`qspirl.agents.lif_native`,
:mod:`qspirl.agents.linear_native`) is built with the C
compiler (``$CC``, else ``cc``) into ``$QSPIRL_CACHE_DIR`` (default ``~/.cache/qspirl``), named by a
digest of its sources, flags and compiler, with its AVX2 flags where the CPU has those instructions
and for the baseline x86-64 otherwise. Both builds run the same operations on vectors of another width, so the same bits
(docs/reproducibility.md, "The circuit's native kernels", "The spiking layers' native kernels" and
"The Linear layers' native kernels").
"""

from __future__ import annotations

import hashlib
import logging
import os
import platform
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from .. import numerics

Wrapper = TypeVar("Wrapper")

#: The C sources, shipped with the package.
SOURCE_DIR: Path = Path(__file__).with_name("csrc")
#: IEEE arithmetic as written: no FMA contraction, no fast-math reassociation (the bits depend on it).
CFLAGS: tuple[str, ...] = ("-O3", "-std=c11", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared")
#: Where the compiled libraries are cached.
CACHE_VARIABLE = "QSPIRL_CACHE_DIR"


class KernelBuildError(RuntimeError):
    """The C compiler is missing or failed; the message says which and how to go on."""


def cache_dir() -> Path:
    """``$QSPIRL_CACHE_DIR``, else ``$XDG_CACHE_HOME/qspirl``, else ``~/.cache/qspirl``."""
    if os.environ.get(CACHE_VARIABLE):
        return Path(os.environ[CACHE_VARIABLE])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "qspirl"


def compiler() -> str:
    """The C compiler: ``$CC``, else ``cc`` or ``gcc`` on PATH."""
    name = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not name:
        raise KernelBuildError("no C compiler (set CC or install gcc)")
    return name


def cpu_has(*features: str) -> bool:
    """Whether this CPU has all these instruction-set ``features`` (an x86-64 Linux CPU listing them in
    /proc/cpuinfo, e.g. ``avx2``, ``fma``)."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        listed = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    return all(f" {feature}" in listed for feature in features)


def build(
    name: str,
    sources: Sequence[Path],
    directory: Path | None = None,
    avx2: bool | None = None,
    avx2_flags: Sequence[str] = ("-mavx2",),
) -> Path:
    """Compile ``sources`` (the first one the translation unit) into library ``name`` in ``directory``
    (default :func:`cache_dir`), with ``avx2_flags`` where the CPU has those instructions
    (``avx2=None``) or ``avx2`` says so, unless a build of these sources, flags and compiler is there
    already; its path. Written atomically, so that parallel jobs can build at once."""
    cc = compiler()
    features = [flag.removeprefix("-m") for flag in avx2_flags]
    use_avx2 = cpu_has(*features) if avx2 is None else avx2
    flags = (*CFLAGS, *avx2_flags) if use_avx2 else CFLAGS
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        raise KernelBuildError(f"C compiler {cc!r} does not run ({error}); set CC") from error
    digest = hashlib.sha256()
    for part in (*(path.read_bytes() for path in sources), " ".join(flags).encode(), version.encode(),
                 platform.machine().encode()):  # fmt: skip
        digest.update(part)
    directory = Path(directory or cache_dir())
    target = directory / f"{name}-{'avx2' if use_avx2 else 'baseline'}-{digest.hexdigest()[:16]}.so"
    if target.exists():
        return target
    directory.mkdir(parents=True, exist_ok=True)
    handle, partial = tempfile.mkstemp(dir=directory, prefix=f".{name}-", suffix=".so")
    os.close(handle)
    command = [cc, *flags, "-o", partial, str(sources[0]), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        Path(partial).unlink(missing_ok=True)
        raise KernelBuildError(f"{' '.join(command)} failed:\n{result.stderr[-2000:]}")
    os.replace(partial, target)
    return target


def enabled(switch: str) -> bool:
    """Whether the environment variable ``switch`` lets native kernels run (anything but ``torch``)."""
    return os.environ.get(switch, "native").strip().lower() != "torch"


def load(
    build_library: Callable[[], Path], wrap: Callable[[Path], Wrapper], switch: str, log: logging.Logger, what: str
) -> Wrapper | None:
    """``wrap`` of the library ``build_library`` builds or finds; None where it cannot be built or loaded,
    with a warning that says ``what`` happens instead (its torch path: same numbers, slower)."""
    try:
        return wrap(build_library())
    except (KernelBuildError, OSError) as error:
        log.warning("%s (same numbers, slower): %s (or set %s=torch)", what, error, switch)
        return None


def warn_mismatch(log: logging.Logger, what: str, path: Path, reference: str) -> None:
    """Say that the kernels ``what`` at ``path`` differ from ``reference`` in the last bits, with the
    likelier cause: the kernels follow the pinned MKL and ATen, so unpinned numerics defeat them."""
    cause = (
        f"{numerics.OPT_OUT}=1 is set, and the kernels reproduce the pinned MKL and ATen, not this CPU's own choices"
        if numerics.native()
        else "a compiler that contracts or reorders float operations?"
    )
    log.warning(
        "%s (%s) differ from %s in the last bits (%s); using %s instead", what, path, reference, cause, reference
    )
