"""Loading a scene: the one path from a YAML file (or a parsed mapping) to a
checked :class:`sphrun.config.SceneConfig`.

``load_config`` reads the file and applies dotted-key overrides;
``parse_config`` validates the schema, runs its cross-field rules, checks the
initial-field formulas (:mod:`sphrun.expressions`) and builds the walls once
(degenerate, non-planar or concave walls are refused).  Every problem is a
:class:`~sphrun.errors.ConfigError` of one line naming the file and the key.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Optional

from pydantic import ValidationError

from . import config as C
from .boundaries import build_walls
from .errors import ConfigError, read_yaml, schema_error
from .expressions import check as check_formula
from .safe_yaml import dump as dump_yaml


def load_config(path: str | Path, overrides: Optional[dict[str, Any]] = None) -> C.SceneConfig:
    """Read and validate a YAML scene file.  ``overrides`` maps dotted keys to values."""
    path = Path(path)
    source = str(path)
    data = read_yaml(path)
    if data is None:
        raise ConfigError(source, None, "file is empty")
    if not isinstance(data, dict):
        raise ConfigError(source, "(top level)", f"must be a mapping of keys, got {type(data).__name__}")
    if data.get("name") is None:
        data["name"] = C.folder_name(path.stem)
    for key, value in (overrides or {}).items():
        try:
            set_dotted(data, key, value)
        except KeyPathError as exc:
            raise ConfigError(source, key, f"cannot set: {exc}") from None
    _resolve_files(data, path.parent)
    return parse_config(data, source)


def _resolve_files(data: dict, folder: Path) -> None:
    """Mesh files named relative to the config file become absolute paths, so the
    resolved config (config.yaml, the trajectory's copy) finds them from anywhere."""
    items = []
    for key in ("boundaries",):
        items += [b for b in data.get(key) or [] if isinstance(b, dict)]
    particles = data.get("particles")
    if isinstance(particles, dict):
        items += [b for b in particles.get("blocks") or [] if isinstance(b, dict)]
    for item in items:
        f = item.get("file")
        if item.get("kind") in ("mesh", "mesh_fill") and isinstance(f, str) and f and not Path(f).is_absolute():
            item["file"] = str((folder / f).resolve())


def parse_config(data: Any, source: str = "<config>") -> C.SceneConfig:
    """Validate a mapping (already parsed YAML) into a SceneConfig or raise ConfigError."""
    if not isinstance(data, dict):
        raise ConfigError(source, "(top level)", f"must be a mapping of keys, got {type(data).__name__}")
    try:
        cfg = C.SceneConfig.model_validate(data)
    except ValidationError as err:
        raise schema_error(source, err, C.SceneConfig, C.KINDS) from None
    try:
        C.check_rules(cfg)
        check_formulas(cfg)
    except C.RuleError as broken:
        raise ConfigError(source, broken.path, broken.message) from None
    build_walls(cfg, source)  # geometry checks: degenerate, non-planar, concave walls
    for i, b in enumerate(cfg.particles.blocks):
        if isinstance(b, C.MeshBlock):  # the file reads, is closed and holds lattice points
            from .scenes import mesh_fill

            mesh_fill(cfg, b, source, f"particles.blocks.{i}")
    return cfg


def check_formulas(cfg: C.SceneConfig) -> None:
    """Every initial-field formula (``particles.blocks.N.fields``) parses and uses
    only the allowed names and functions; raise RuleError for the first that does not."""
    for i, b in enumerate(cfg.particles.blocks):
        if b.fields is None:
            continue
        items = [(f"velocity.{k}", t) for k, t in enumerate(b.fields.velocity or [])]
        items += [(k, getattr(b.fields, k)) for k in ("pressure", "density", "energy", "temperature")
                  if getattr(b.fields, k)]
        for key, text in items:
            try:
                check_formula(text, cfg.dimension)
            except ValueError as exc:
                raise C.RuleError(f"particles.blocks.{i}.fields.{key}", str(exc)) from None


class KeyPathError(ValueError):
    """A dotted key that cannot be set: through a value that is not a mapping or a
    list, or with an index a list does not have."""


_INDEX = re.compile(r"[0-9]{1,9}")


def set_dotted(data: dict, key: str, value: Any) -> None:
    """Set ``data['a']['b'][0]['c'] = value`` for key ``a.b.0.c``, creating mappings
    (a missing or null value on the way becomes one).  A list takes only an index
    it has; raise :class:`KeyPathError` for a key that cannot be set."""
    parts = key.split(".")
    node: Any = data
    for depth, part in enumerate(parts):
        where = ".".join(parts[:depth]) or "the top level"
        last = depth == len(parts) - 1
        if isinstance(node, list):
            if not _INDEX.fullmatch(part):
                raise KeyPathError(f"{where} is a list: {part!r} is not an index (0 to {len(node) - 1})")
            if int(part) >= len(node):
                entries = f"{len(node)} entr{'y' if len(node) == 1 else 'ies'}"
                raise KeyPathError(f"{where} has {entries}: no index {int(part)}")
            part = int(part)
        elif not isinstance(node, dict):
            kind = "a number" if isinstance(node, (int, float)) and not isinstance(node, bool) else \
                f"a {type(node).__name__}"
            shown = repr(node)
            raise KeyPathError(f"{where} is {kind} ({shown[:40] + '...' if len(shown) > 40 else shown}): "
                               f"it has no key {part!r}")
        if last:
            node[part] = value
        else:
            if (node.get(part) if isinstance(node, dict) else node[part]) is None:
                node[part] = {}
            node = node[part]


def dump_config(cfg: C.SceneConfig) -> str:
    """The resolved config (all defaults filled in) as YAML text."""
    return dump_yaml(cfg.model_dump(mode="json"))
