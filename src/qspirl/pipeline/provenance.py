"""Which library code a pipeline job executes, as one digest: the rerun trigger for library changes.

Snakemake reruns a job when its params change, so every rule passes the digest of the ``qspirl``
modules its script executes as a param (``workflow/rules/common.smk``, docs/reliability.md). The
modules are found from the script's imports and their imports in turn, read with :mod:`ast`
from the files that the jobs will import, without executing them (planning stays light: no torch,
no qiskit). The digest is of each module's syntax tree, so comments and layout count for nothing
and every other change, a function body included, reruns exactly the jobs that execute it.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import os
from collections.abc import Iterable
from pathlib import Path

from ..errors import QspirlError

PACKAGE: str = "qspirl"
#: Package data the modules read (module → files under the package directory): part of their code.
MODULE_DATA: dict[str, tuple[str, ...]] = {f"{PACKAGE}.report.paper_results": ("data/paper_results.csv",)}


def package_dir() -> Path:
    """The directory of the ``qspirl`` package that ``import qspirl`` finds (and the jobs import)."""
    spec = importlib.util.find_spec(PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise QspirlError(f"the {PACKAGE} package is not importable; install it (make venv) or set PYTHONPATH")
    return Path(next(iter(spec.submodule_search_locations)))


def module_file(module: str, root: Path) -> Path | None:
    """The source file of ``qspirl`` module ``module`` under ``root`` (the package directory), or None."""
    parts = module.split(".")[1:]
    candidates = [root.joinpath(*parts, "__init__.py")]
    if parts:
        candidates.insert(0, root.joinpath(*parts).with_suffix(".py"))
    return next((path for path in candidates if path.is_file()), None)


def imported_modules(source: str, package: str | None = None) -> set[str]:
    """The ``qspirl`` module names that ``source`` imports (anywhere in it), absolutely or relatively.

    ``package`` is the package the importing module lies in, to resolve relative imports; a script
    outside the package has None (its relative imports, if any, are not the package's).
    """
    return _imports(ast.parse(source), package)


def _imports(tree: ast.AST, package: str | None) -> set[str]:
    """The ``qspirl`` module names that the syntax tree ``tree`` imports (see :func:`imported_modules`)."""
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if _in_package(alias.name)}
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node, package)
            if base is not None and _in_package(base):
                found.add(base)
                found |= {f"{base}.{alias.name}" for alias in node.names}  # `from . import state`
    return found


def module_closure(roots: Iterable[str], root: Path) -> dict[str, Path]:
    """Every ``qspirl`` module that importing ``roots`` executes (the packages' ``__init__`` too), with its file."""
    pending, seen = [PACKAGE, *roots], {}
    while pending:
        name = pending.pop()
        if name in seen:
            continue
        path = module_file(name, root)
        if path is None:  # `from .x import name` adds x.name, which is an attribute, not a module
            continue
        seen[name] = path
        pending.append(name.rpartition(".")[0] or PACKAGE)  # importing a module runs its package first
        pending.extend(_parsed(path, path.stat().st_mtime_ns, _package_of(name, path))[0])
    return dict(sorted(seen.items()))


def code_digest(roots: Iterable[str], root: Path | None = None) -> str:
    """SHA-256 (hex, 16 characters) of the syntax trees (and data) of ``module_closure(roots)``."""
    root = package_dir() if root is None else root
    digest = hashlib.sha256()
    for name, path in module_closure(roots, root).items():
        digest.update(f"{name}\0{_parsed(path, path.stat().st_mtime_ns, _package_of(name, path))[1]}\0".encode())
        for data in MODULE_DATA.get(name, ()):
            digest.update((root / data).read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def script_digest(script: str | os.PathLike[str], root: Path | None = None) -> str:
    """The :func:`code_digest` of the ``qspirl`` modules that a workflow script imports."""
    return code_digest(imported_modules(Path(script).read_text(encoding="utf-8")), root)


@functools.cache
def _parsed(path: Path, mtime_ns: int, package: str) -> tuple[frozenset[str], str]:
    """A module's ``qspirl`` imports and the SHA-256 of its syntax tree; parsed once per file version."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return frozenset(_imports(tree, package)), hashlib.sha256(ast.dump(tree).encode()).hexdigest()


def _in_package(name: str) -> bool:
    """True for ``qspirl`` and its submodules."""
    return name == PACKAGE or name.startswith(f"{PACKAGE}.")


def _package_of(name: str, path: Path) -> str:
    """The package a module's relative imports start from: itself for a package, else its parent."""
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _resolve(node: ast.ImportFrom, package: str | None) -> str | None:
    """The absolute module name of a ``from … import`` statement, or None when it cannot be resolved."""
    if node.level == 0:
        return node.module
    if package is None:
        return None
    parts = package.split(".")
    if node.level - 1 >= len(parts):
        return None
    base = ".".join(parts[: len(parts) - (node.level - 1)])
    return f"{base}.{node.module}" if node.module else base
