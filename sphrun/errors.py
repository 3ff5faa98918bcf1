"""Exceptions that the CLI turns into one clear line and an exit code, and the
one place that words the problems of a YAML file (unreadable, not YAML, or
rejected by its pydantic schema) as such a line."""

from __future__ import annotations

import os
import stat
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional

from pydantic import BaseModel, ValidationError

from .safe_yaml import MAX_BYTES, YamlRefused, parse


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


# ----------------------------------------------------------------------- YAML files
_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def read_text(path: str | Path, limit: int) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes, else a ConfigError
    naming the file.  A FIFO, device or directory is refused from its ``stat``,
    before it is opened; the file is then opened without blocking and checked
    again, so one swapped in meanwhile cannot hang the read either."""
    source = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ConfigError(source, None, "file not found") from None
    except OSError as exc:
        raise ConfigError(source, None, f"cannot read: {exc.__class__.__name__}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(source, None, "cannot read: IsADirectoryError")
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(source, None, f"cannot read: {_kind(st.st_mode)}, not a regular file")
    if st.st_size > limit:
        raise ConfigError(source, None, f"cannot read: {st.st_size:,} bytes, larger than the "
                                        f"{limit // 2**20} MiB a config may have")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as f:
            st = os.fstat(f.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise ConfigError(source, None, f"cannot read: {_kind(st.st_mode)}, not a regular file")
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise ConfigError(source, None, "file not found") from None
    except OSError as exc:
        raise ConfigError(source, None, f"cannot read: {exc.__class__.__name__}") from None
    if len(data) > limit:
        raise ConfigError(source, None, f"cannot read: larger than the {limit // 2**20} MiB a config may have")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(source, None, "cannot read: UnicodeDecodeError") from None


def read_yaml(path: str | Path) -> Any:
    """The parsed content of a YAML file (None for an empty one), read by
    :func:`sphrun.safe_yaml.parse` (bounded, no duplicate keys).

    A missing or unreadable file, a YAML syntax error and a refused document are
    ConfigErrors naming the file (and the key where one applies), e.g.
    ``x.yaml: not valid YAML: line 2: expected ',' or ']'`` or
    ``x.yaml: time.end: duplicate key (line 9; first at line 4)``."""
    text = read_text(path, MAX_BYTES)
    try:
        return parse(text)
    except YamlRefused as exc:
        raise ConfigError(str(path), exc.path, exc.message) from None


@dataclass(frozen=True)
class Wording:
    """How the schema errors of one kind of file are worded (scene files by default)."""

    valid_keys: str = "valid keys"  # an unknown key ends "(valid keys: a, b)"
    sort_keys: bool = True          # those keys sorted, else in the schema's order
    bounds: bool = True             # "must be >= 1" rather than "must be greater than or equal to 1"
    quote_keys: bool = True         # an unprintable, blank or padded key in the path shown as its repr
    value_width: int = 60           # an offending value's repr is cut to this many characters...
    ellipsis: bool = True           # ...the last three of them "..."


#: Sweep files: the valid top-level keys in the schema's order, bounds in words,
#: keys as written, the value cut after 74 characters.
SWEEP_WORDING = Wording(valid_keys="valid", sort_keys=False, bounds=False, quote_keys=False, value_width=74,
                        ellipsis=False)

_BOUNDS = (
    ("Input should be greater than or equal to", "must be >="),
    ("Input should be less than or equal to", "must be <="),
    ("Input should be greater than", "must be >"),
    ("Input should be less than", "must be <"),
)


def schema_error(source: str, err: ValidationError, model: type[BaseModel],
                 kinds: Optional[Mapping[str, type[BaseModel]]] = None, wording: Wording = Wording()) -> ConfigError:
    """The first problem pydantic found in a file validated against ``model``, as a ConfigError
    naming the dotted key path, e.g. ``material.eos.gamma: must be > 1, got 0.5``.

    ``kinds`` maps the tags of tagged unions (``kind: tait``) to their models: a
    tag in pydantic's location is left out of the path, and an unknown key below it
    lists the keys of that model.  Fields are named by their YAML alias."""
    kinds = kinds or {}
    aliases = {name: f.alias for name, f in model.model_fields.items() if f.alias}
    e = err.errors()[0]
    parts = [aliases.get(str(x), str(x)) for x in e["loc"] if not (isinstance(x, str) and x in kinds)]
    if wording.quote_keys:  # keys come from the user's file: keep the path one line and visible
        parts = [p if p.isprintable() and p.strip() == p and p else repr(p) for p in parts]
    path = ".".join(parts) or "(top level)"
    if e["type"] == "extra_forbidden":
        keys = _field_keys(_model_at(model, e["loc"][:-1], kinds))
        keys = sorted(keys) if wording.sort_keys else keys
        return ConfigError(source, path, "unknown key" + (f" ({wording.valid_keys}: {', '.join(keys)})" if keys else ""))
    msg = e["msg"].replace("Value error, ", "")
    if wording.bounds:
        for long, short in _BOUNDS:
            msg = msg.replace(long, short)
    msg = msg.replace("Input should be", "must be").replace("Field required", "missing required key")
    if e["type"] != "missing" and "input" in e and not isinstance(e["input"], (dict, list)):
        got = repr(e["input"])
        if len(got) > wording.value_width:
            got = got[:wording.value_width - 3] + "..." if wording.ellipsis else got[:wording.value_width]
        msg += f", got {got}"
    return ConfigError(source, path, msg)


def _model_at(model: type[BaseModel], loc: tuple, kinds: Mapping[str, type[BaseModel]]) -> type[BaseModel]:
    """The model that holds the key at ``loc``: walk its fields, list indices and union tags."""
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:  # a union tag: the member of that name
            model = kinds.get(part, model)
        else:
            model = _model_in(field.annotation) or model
    return model


def _model_in(annotation: Any) -> Optional[type[BaseModel]]:
    """The first model named in a type annotation (list[X], Optional[X], Union[X, Y]...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _field_keys(model: type[BaseModel]) -> list[str]:
    """The YAML keys of a model in their declared order."""
    return [f.alias or name for name, f in model.model_fields.items()]
