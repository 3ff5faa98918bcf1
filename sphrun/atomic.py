"""Files replaced whole: a reader, a kill or a full disk never leaves half of one.

Each write goes to a new temporary file of a random name in the same folder,
created exclusively (``O_EXCL | O_NOFOLLOW``: never a user's file of the same
name, never through a link), and is then renamed over the target."""

from __future__ import annotations

import contextlib
import os
import re
import secrets
from pathlib import Path


def new_file(folder: Path | str, prefix: str, suffix: str) -> tuple[int, str]:
    """A new file of a random name in ``folder``, opened for writing; O_EXCL makes
    it fail rather than open an existing file or follow a link.  Mode 0666 less
    the umask, as a plain open would give (mkstemp gives 0600)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(100):
        name = os.path.join(folder, f"{prefix}{secrets.token_hex(6)}{suffix}")
        try:
            return os.open(name, flags, 0o666), name
        except FileExistsError:
            continue
    raise FileExistsError(f"{folder}: no free temporary name")


def replace_text(path: Path | str, text: str) -> None:
    """Write ``text`` to ``path`` atomically (OSError as the writes raise it; the
    temporary file is removed and the old ``path`` left as it was)."""
    path = Path(path)
    fd, tmp = new_file(path.parent, f".{path.name}.", ".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def stale_temporaries(folder: Path | str, names) -> list[Path]:
    """The temporary files :func:`new_file` made for ``names`` in ``folder`` that a
    killed process left behind (``.NAME.<12 hex digits>.tmp``, plain files only:
    never a link, never a name a user would pick)."""
    folder = Path(folder)
    pattern = re.compile(r"\.(%s)\.[0-9a-f]{12}\.tmp" % "|".join(re.escape(n) for n in names))
    try:
        entries = list(folder.iterdir())
    except OSError:
        return []
    return sorted(p for p in entries if pattern.fullmatch(p.name) and p.is_file() and not p.is_symlink())
