"""The TOML text of an argument that is either a file path or TOML text (one place for the
functions that take ``path_or_toml``)."""

from __future__ import annotations

import os

from .errors import TelerehabIOError


def toml_text(path_or_toml: str | os.PathLike[str]) -> str:
    """The file's text when ``path_or_toml`` names a file, else the argument itself when it
    looks like TOML (has a newline or ``=``). A path that cannot be read raises
    :class:`TelerehabIOError` keyed ``path_or_toml`` with ``filename`` the path."""
    text = os.fspath(path_or_toml)
    if "\n" not in text and os.path.exists(text):
        try:
            with open(text, encoding="utf-8") as fh:
                return fh.read()
        except OSError as e:
            raise TelerehabIOError(
                f"cannot read `{path_or_toml}`: {e.strerror or e}", "path_or_toml", text
            ) from e
    if "\n" not in text and "=" not in text:
        raise TelerehabIOError(f"cannot read `{path_or_toml}`: no such file", "path_or_toml", text)
    return text
