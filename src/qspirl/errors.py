"""Errors meant for people: each names the problem and the fix."""

import importlib
from types import ModuleType


class QspirlError(Exception):
    """Base class of every error the library raises on purpose."""


class ConfigError(QspirlError, ValueError):
    """A configuration value is missing, unknown or out of range."""


class ArtefactError(QspirlError):
    """An artefact on disk is missing, corrupt or of the wrong kind."""


class UnreachableGoalError(QspirlError):
    """No 8-connected path leads from start to goal around the static obstacles."""


class CredentialsError(QspirlError):
    """A remote backend was asked for but its credentials are not in the environment."""


class MissingExtraError(QspirlError, ImportError):
    """A feature needs an optional dependency (a ``pip install 'qspirl[extra]'``) that is not installed."""


def import_extra(module: str, extra: str, purpose: str) -> ModuleType:
    """Import ``module`` of an optional extra (pyproject.toml), or raise MissingExtraError naming it.

    Only ``module`` (or a package above it) missing is translated; a dependency missing inside an
    installed one propagates as it is.
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is None or not (module == exc.name or module.startswith(f"{exc.name}.")):
            raise
        raise MissingExtraError(f"{purpose} needs {module.split('.')[0]}: pip install 'qspirl[{extra}]'") from exc


def reject_unknown_keys(section: str, values: object, known: object) -> None:
    """Raise ConfigError naming the keys of ``values`` that are not in ``known``, and the allowed ones."""
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ConfigError(f"{section} keys {unknown} are unknown; allowed: {sorted(known)}")
