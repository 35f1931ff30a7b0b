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
