"""Atomic artefact writes and the provenance block every artefact carries."""

from __future__ import annotations

import ast
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, suppress
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import numerics
from .errors import ArtefactError

if TYPE_CHECKING:
    import pandas as pd

#: Packages whose versions are recorded in every artefact's provenance.
TRACKED_PACKAGES = (
    "qspirl",
    "numpy",
    "torch",
    "pennylane",
    "snntorch",
    "qiskit",
    "qiskit-aer",
    "qiskit-ibm-runtime",
    "gymnasium",
    "pandas",
    "pyarrow",
)
#: The rule that writes each kind of pipeline artefact (docs/pipeline.md), matched on the
#: path from its ``results/`` folder on; a reader's error names it, so the fix is one command.
ARTEFACT_RULES: tuple[tuple[str, str], ...] = (
    (r"runs/[^/]+/[^/]+/[^/]+/seed\d+/(model\.pt|train_log\.parquet|meta\.json)", "train"),
    (r"runs/[^/]+/[^/]+/[^/]+/seed\d+/qtable\.npz", "run_qtable"),
    (r"runs/[^/]+/[^/]+/[^/]+/seed\d+/val_episodes\.parquet", "validate"),
    (r"selected/[^/]+/[^/]+\.json", "select"),
    (r"qtables/[^/]+/[^/]+/seed\d+\.npz", "seed_qtable"),
    (r"qtables/[^/]+/[^/]+\.npz", "qtable"),
    (r"eval/[^/]+/[^/]+/seed\d+\.parquet", "evaluate_seed"),
    (r"eval/[^/]+/[^/]+\.parquet", "evaluate"),
    (r"tables/(seed_metrics|seed_summary)\.parquet", "seed_summary"),
    (r"tables/main_results\.parquet", "aggregate"),
    (r"tables/agent_comparison\.parquet", "compare_agents"),
    (r"tables/vs_paper\.parquet", "versus_paper"),
    (r"tables/paper_claims\.parquet", "paper_claims"),
    (r"tables/noisy_eval_[^/]+\.parquet", "noisy_eval"),
    (r"hardware/[^/]+/(episode\.parquet|metrics\.json)", "hardware"),
    (r"hardware/[^/]+/noisy_[^/]+", "noisy_eval"),
)


def rebuild_hint(path: str | os.PathLike[str], missing: bool = False) -> str:
    """How to (re)build ``path``: the rule that writes it and the command, or a general fix off the pipeline."""
    match = re.search(r"(?:^|/)(results/(.+))$", Path(path).as_posix())
    rule = next((rule for pattern, rule in ARTEFACT_RULES if match and re.fullmatch(pattern, match.group(2))), None)
    if rule is None:
        return "run the command that writes it" if missing else "rerun the command that wrote it (it overwrites it)"
    force = "" if missing else "--force "
    return (
        f"{'build' if missing else 'rebuild'} it with the `{rule}` rule: snakemake --cores 2 {force}{match.group(1)} "
        "(with your --configfile), then rerun your command"
    )


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` only if the block succeeds.

    Durable as well as atomic: the data is fsynced before the rename and the directory after it, so
    a crash right after a finished job leaves the old file or the whole new one, never an empty one.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp's 0600 would survive the rename
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        _fsync(tmp, os.O_RDONLY)
        os.replace(tmp, target)
        _fsync(target.parent, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    finally:
        tmp.unlink(missing_ok=True)


def current_umask() -> int:
    """The process's umask (read by setting it and putting it back: os has no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: What each kind of artefact is, and the command that takes it: a reader given a file of another
#: kind names it rather than calling it corrupt (docs/cli.md).
FILE_KINDS: dict[str, str] = {
    "model": "a trained model (model.pt); `qspirl qtable MODEL --out TABLE.npz` converts it",
    "qtable": "a Q-table (.npz); `qspirl evaluate TABLE` evaluates it",
    "parquet": "a Parquet table; read it with pandas.read_parquet",
    "json": "a JSON file; read it with json.load",
}


def file_kind(path: str | os.PathLike[str]) -> str | None:
    """Which artefact ``path`` holds, from its first bytes: a key of :data:`FILE_KINDS`, or None."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(4)
        if head == b"PAR1":
            return "parquet"
        if head.lstrip()[:1] in (b"{", b"["):
            return "json"
        if zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as archive:
                names = archive.namelist()
            if any(name.endswith("data.pkl") for name in names):
                return "model"
            if "q.npy" in names:
                return "qtable"
    except (OSError, zipfile.BadZipFile):
        return None
    return None


def wrong_kind(path: str | os.PathLike[str], expected: str, wanted_by: str) -> str | None:
    """The error for a readable file of another kind than ``expected`` (what it is, which command
    wants it), else None; such a file is never called corrupt nor advised for deletion."""
    kind = file_kind(path)
    if kind is None or kind == expected:
        return None
    return f"{path} is not {wanted_by}: it is {FILE_KINDS[kind]}"


def _fsync(path: Path, flags: int) -> None:
    """Flush ``path`` (a file, or a directory's entries) to the disk."""
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | os.PathLike[str], write: Callable[[Path], Any]) -> Path:
    """Call ``write(tmp_path)`` and move the result onto ``path`` in one rename."""
    with atomic_path(path) as tmp:
        write(tmp)
    return Path(path)


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    text = json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n"
    return write_atomic(path, lambda tmp: tmp.write_text(text))


def read_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a JSON artefact, with an error that names the file and the fix when it is bad."""
    path = Path(path)
    if not path.exists():
        raise ArtefactError(f"{path} is missing: {rebuild_hint(path, missing=True)}")
    if message := wrong_kind(path, "json", "a JSON file"):
        raise ArtefactError(message)
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ArtefactError(f"{path} is not valid JSON ({exc}): {rebuild_hint(path)}") from exc


def write_parquet(path: str | os.PathLike[str], frame: pd.DataFrame, meta: Mapping[str, Any]) -> Path:
    """Write ``frame`` as Parquet with ``meta`` stored as JSON under the schema key ``qspirl``.

    pandas and pyarrow are imported by the Parquet functions alone: the jobs that write only arrays
    (a run's Q-table) start without them, about half a second sooner each.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    existing = table.schema.metadata or {}
    encoded = json.dumps(meta, sort_keys=True, default=_json_default).encode()
    table = table.replace_schema_metadata({**existing, b"qspirl": encoded})
    return write_atomic(path, lambda tmp: pq.write_table(table, tmp))


def _read_arrow(path: str | os.PathLike[str], read: Callable[[Path], Any]) -> Any:
    """``read(path)`` of a Parquet artefact, with an error naming the file when it is missing or corrupt."""
    import pyarrow as pa

    path = Path(path)
    if not path.exists():
        raise ArtefactError(f"{path} is missing: {rebuild_hint(path, missing=True)}")
    if message := wrong_kind(path, "parquet", "a Parquet table"):
        raise ArtefactError(message)
    try:
        return read(path)
    except (OSError, pa.ArrowException) as exc:
        raise ArtefactError(f"{path} is not a readable Parquet file ({exc}): {rebuild_hint(path)}") from exc


def read_parquet(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a Parquet artefact, with an error naming the file when it is missing or corrupt."""
    import pandas as pd

    return _read_arrow(path, pd.read_parquet)


def parquet_meta(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The provenance block that :func:`write_parquet` stored in ``path`` (its schema alone is read)."""
    import pyarrow.parquet as pq

    metadata_ = _read_arrow(path, pq.read_schema).metadata or {}
    return json.loads(metadata_.get(b"qspirl", b"{}"))


def git_commit() -> str | None:
    """The commit of the checkout this package was imported from, with '-dirty' if modified."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return f"{commit}-dirty" if dirty else commit


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages that decide the numbers."""
    versions: dict[str, str | None] = {}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def torch_build() -> dict[str, str | None] | None:
    """The installed torch build: ``version`` with its local tag (``2.13.0+cpu``, ``2.13.0+cu130``),
    the ``cuda`` (or ``hip``) version it was built for, None for the CPU build, and ``build`` in words.

    Read from the imported ``torch.version`` when a job has imported torch, else from that module's
    file without importing torch (a rule that never uses torch stays light); None without torch.
    The lock pins torch by version only, so either build of it may be installed (``make venv``).
    """
    module = sys.modules.get("torch.version")
    if module is not None:
        fields = {key: getattr(module, key, None) for key in ("__version__", "cuda", "hip")}
    else:
        try:
            source = metadata.distribution("torch").locate_file("torch/version.py")
            fields = _version_fields(Path(os.fspath(source)).read_text(encoding="utf-8"))
        except (metadata.PackageNotFoundError, OSError, SyntaxError):
            return None
    version, cuda, hip = fields.get("__version__"), fields.get("cuda"), fields.get("hip")
    build = f"CUDA {cuda}" if cuda else f"ROCm {hip}" if hip else "CPU"
    return {"version": version, "cuda": cuda, "hip": hip, "build": build}


def _version_fields(source: str) -> dict[str, Any]:
    """The constants that ``torch/version.py`` assigns (``__version__ = '2.13.0+cpu'``, ``cuda = None``)."""
    fields: dict[str, Any] = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target, value = node.targets[0], node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            target, value = node.target, node.value
        else:
            continue
        if isinstance(target, ast.Name):
            with suppress(ValueError):
                fields[target.id] = ast.literal_eval(value)
    return fields


def torch_notice(build: Mapping[str, str | None] | None) -> str:
    """One line on the torch build that is installed (``make venv`` prints it)."""
    if build is None:
        return "notice: torch is not installed"
    line = f"notice: torch {build['version']}, the {build['build']} build"
    if build["build"] == "CPU":
        return line
    return (
        f"{line}: pip found no CPU build on offer (it runs on the CPU as well; for the CPU build: "
        "PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu make clean-venv venv)"
    )


def provenance(config: Mapping[str, Any] | None = None, seed: int | None = None) -> dict[str, Any]:
    """Config, seed, versions, torch build, numerics (pins, CPU, capability), git commit and time: what every
    artefact records about its making."""
    return {
        "config": dict(config or {}),
        "seed": seed,
        "versions": package_versions(),
        "torch": torch_build(),
        "numerics": numerics.report(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "git_commit": git_commit(),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _json_default(value: Any) -> Any:
    """Make numpy scalars, paths and tuples JSON-serialisable."""
    if hasattr(value, "item"):
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (Path, os.PathLike)):
        return os.fspath(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
