"""Errors meant for people: each names the problem and the fix."""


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


def reject_unknown_keys(section: str, values: object, known: object) -> None:
    """Raise ConfigError naming the keys of ``values`` that are not in ``known``, and the allowed ones."""
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ConfigError(f"{section} keys {unknown} are unknown; allowed: {sorted(known)}")
