"""Exceptions that the CLI turns into one clear line and an exit code."""

from __future__ import annotations

from typing import Optional


def one_line(text: str) -> str:
    """Escape anything that is not printable (user-supplied keys or values may
    hold newlines or control characters), so an error stays one line."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


class SphrunError(Exception):
    """Base class: a user-facing error (exit code 2, no traceback)."""

    exit_code = 2

    def __str__(self) -> str:
        return one_line(super().__str__())


class ConfigError(SphrunError):
    """A bad scene: names the file, the key path and what is wrong."""

    def __init__(self, source: str, path: Optional[str], message: str):
        self.source = source
        self.path = path
        self.message = message
        where = f"{source}: {path}: " if path else f"{source}: "
        super().__init__(where + message)


class OutputError(SphrunError):
    """The output folder cannot be used (exists without --overwrite, not writable...)."""
