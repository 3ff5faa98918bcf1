"""Loading a scene: the one path from a YAML file (or a parsed mapping) to a
checked :class:`sphrun.config.SceneConfig`.

``load_config`` reads the file and applies dotted-key overrides;
``parse_config`` validates the schema, runs its cross-field rules, checks the
initial-field formulas (:mod:`sphrun.expressions`) and builds the walls once
(degenerate, non-planar or concave walls are refused).  Every problem is a
:class:`~sphrun.errors.ConfigError` of one line naming the file and the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import yaml
from pydantic import ValidationError

from . import config as C
from .boundaries import build_walls
from .errors import ConfigError, read_yaml, schema_error
from .expressions import check as check_formula


def load_config(path: str | Path, overrides: Optional[dict[str, Any]] = None) -> C.SceneConfig:
    """Read and validate a YAML scene file.  ``overrides`` maps dotted keys to values."""
    path = Path(path)
    source = str(path)
    data = read_yaml(path)
    if data is None:
        raise ConfigError(source, None, "file is empty")
    if isinstance(data, dict) and data.get("name") is None:
        data["name"] = path.stem
    for key, value in (overrides or {}).items():
        set_dotted(data, key, value)
    return parse_config(data, source)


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
    return cfg


def check_formulas(cfg: C.SceneConfig) -> None:
    """Every initial-field formula (``particles.blocks.N.fields``) parses and uses
    only the allowed names and functions; raise RuleError for the first that does not."""
    for i, b in enumerate(cfg.particles.blocks):
        if b.fields is None:
            continue
        items = [(f"velocity.{k}", t) for k, t in enumerate(b.fields.velocity or [])]
        items += [(k, getattr(b.fields, k)) for k in ("pressure", "density") if getattr(b.fields, k)]
        for key, text in items:
            try:
                check_formula(text, cfg.dimension)
            except ValueError as exc:
                raise C.RuleError(f"particles.blocks.{i}.fields.{key}", str(exc)) from None


def set_dotted(data: dict, key: str, value: Any) -> None:
    """Set ``data['a']['b'][0]['c'] = value`` for key ``a.b.0.c``, creating mappings."""
    parts = key.split(".")
    node: Any = data
    for part in parts[:-1]:
        if isinstance(node, list):
            node = node[int(part)]
        else:
            node = node.setdefault(part, {})
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def dump_config(cfg: C.SceneConfig) -> str:
    """The resolved config (all defaults filled in) as YAML text."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)
