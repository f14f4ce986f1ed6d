"""Exceptions raised by telerehab. All derive from :class:`TelerehabError`.

Each carries ``key``: the offending parameter or scenario key (dotted path), or ``None``.
"""

from __future__ import annotations


class TelerehabError(Exception):
    """Base of every telerehab error."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.key = key


class ConfigError(TelerehabError, ValueError):
    """A controller parameter was refused (``key`` names it)."""


class ScenarioError(TelerehabError, ValueError):
    """A scenario key is missing, unknown, mistyped or out of range (``key`` is its path)."""


class UnknownReproductionError(TelerehabError, KeyError):
    """No reproduction of that name."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.message


class TelerehabIOError(TelerehabError, OSError):
    """A file could not be read or written."""


class ArrayError(TelerehabError, ValueError):
    """An array argument has the wrong dtype or shape (``key`` names the argument)."""


class ModelError(TelerehabError, ValueError):
    """A robot or plant model was refused (e.g. a malformed URDF, a singular pose)."""


class SingularConfigurationError(ModelError):
    """A robot configuration is at or too near a kinematic singularity."""
