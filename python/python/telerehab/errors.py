"""Exceptions raised by telerehab. All derive from :class:`TelerehabError`.

Each carries ``key``, naming what was refused as the caller wrote it: the controller parameter
(``"xi_p"``), the function argument (``"name"`` of :func:`telerehab.reproduce`,
``"path_or_toml"`` of :func:`telerehab.run_scenario`, ``"path"`` of :func:`telerehab.read_mcap`
and :func:`telerehab.plot.save`, ``"f_th_hat"``, ``"device"``, ``"q"``) or the scenario key as
a dotted path (``"runs[0].stabiliser.gamma_w"``). Every error the package raises has a key;
``None`` is left only for errors built by hand without one. File errors
(:class:`TelerehabIOError`) also carry the path in ``filename``, as ``OSError`` does.
"""

from __future__ import annotations


class TelerehabError(Exception):
    """Base of every telerehab error: ``message`` (one line) and ``key`` (see the module)."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.key = key

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.message!r}, key={self.key!r})"


class ConfigError(TelerehabError, ValueError):
    """A controller parameter was refused (``key`` names it)."""


class ScenarioError(TelerehabError, ValueError):
    """A scenario key is missing, unknown, mistyped or out of range (``key`` is its path)."""


class UnknownReproductionError(TelerehabError, KeyError):
    """No reproduction of that name (``key`` is ``"name"``, the argument of
    :func:`telerehab.reproduce`; the message quotes the name given)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.message


class TelerehabIOError(TelerehabError, OSError):
    """A file could not be read or written (``key`` names the path argument, ``filename``
    is the path)."""

    def __init__(self, message: str, key: str | None = None, filename: str | None = None):
        super().__init__(message, key)
        self.filename = filename

    def __str__(self) -> str:  # OSError would format errno and filename
        return self.message


class ArrayError(TelerehabError, ValueError):
    """An array argument has the wrong dtype or shape (``key`` names the argument)."""


class ModelError(TelerehabError, ValueError):
    """A robot or plant model was refused (e.g. a malformed URDF; ``key`` is ``"device"``)."""


class SingularConfigurationError(ModelError):
    """A robot configuration is at or too near a kinematic singularity (``key`` is ``"q"``)."""
