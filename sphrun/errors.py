"""Exceptions that the CLI turns into one clear line and an exit code."""

from __future__ import annotations

from typing import Optional


class SphrunError(Exception):
    """Base class: a user-facing error (exit code 2, no traceback)."""

    exit_code = 2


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
