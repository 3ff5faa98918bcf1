"""The points of a sweep: its grid or list expanded, each point's folder name, label and config.

:func:`expand` turns a sweep file's ``grid`` (a cartesian product) or
``points`` (a list) into points, dicts of dotted config key -> value, and
remembers which sweep key set each value, so an error names it.
:func:`slug` is a point's folder name, :func:`label` its short label in
tables and figures, and :func:`resolve_config` its scene config: the base
scene with the sweep's ``set`` and the point's values applied.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import dump_config, load_config
from ..errors import ConfigError
from .table import COLUMNS, format_value

if TYPE_CHECKING:
    from .schema import SweepFile

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*$")


def slug(values: dict[str, Any]) -> str:
    """``{"particles.spacing": 0.005, "time.cfl": 0.1}`` -> ``particles.spacing=0.005,time.cfl=0.1``."""
    parts = [f"{k}={Path(str(v)).stem if k == 'base' else format_value(v)}" for k, v in values.items()]
    s = re.sub(r"[^A-Za-z0-9_.=,+\-]", "_", ",".join(parts)) or "base"
    if s.startswith("."):
        s = "_" + s[1:]
    if len(s) > 120:
        s = s[:100] + "-" + digest(values)[:10]
    return s


def digest(obj: Any) -> str:
    """A stable hex hash of a JSON-able value (dict keys sorted)."""
    return hashlib.sha1(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def label(values: dict[str, Any]) -> str:
    """Short label of a point: last part of each key = value."""
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={Path(str(v)).stem if k == 'base' else format_value(v)}"
                     for k, v in values.items())


def _sweep_key(key: str) -> str:
    return "set." + key


def resolve_config(source, base, overrides, values, origin, spec, point_slug):
    """The point's resolved config; a bad key or value names the sweep key that set it."""
    if not base.is_file():
        raise ConfigError(source, origin.get("base", "base"), f"{base}: file not found")
    try:
        cfg = load_config(base, overrides)
        dump_config(cfg)
        return cfg
    except ConfigError as exc:
        bad = exc.path or ""
        at = next((origin[k] for k in values if k != "base" and (bad == k or bad.startswith(k + ".")
                                                                 or k.startswith(bad + ".") or k == bad)), None)
        if at is None:
            at = next((_sweep_key(k) for k in spec.fixed if bad == k or bad.startswith(k + ".")
                       or k.startswith(bad + ".")), None)
        if at is None:  # the base itself is bad, or the error surfaced under another key
            at = next(iter(origin.values()), "base")
        raise ConfigError(source, at, f"point {point_slug}: {exc.path + ': ' if exc.path else ''}{exc.message} "
                                      f"(in {base.name})") from None
    except (TypeError, ValueError, IndexError, AttributeError, KeyError) as exc:
        # set_dotted into something that is not a mapping or list
        key = next(iter(values), None)
        raise ConfigError(source, origin.get(key, "set") if key else "set",
                          f"point {point_slug}: cannot set this key in {base.name} ({type(exc).__name__}: {exc})") \
            from None


def expand(source: str, spec: SweepFile) -> tuple[list[str], list[dict[str, Any]], list[dict[str, str]]]:
    """(varied keys, points, origins) of a sweep file's ``grid`` (the cartesian product) or ``points``.

    ``origins[i][key]`` is the sweep key that set the point's value of ``key``
    (``grid.time.cfl``, ``points.2.kernel.hdx``), for error messages.  Empty or
    repeated values, repeated points and keys that are not dotted config keys
    raise :class:`ConfigError`."""
    where: list[dict[str, str]] = []
    points: list[dict[str, Any]] = []
    if spec.grid is not None:
        for k, vals in spec.grid.items():
            if not vals:
                raise ConfigError(source, f"grid.{k}", "needs at least one value")
            dup = [v for i, v in enumerate(vals) if v in vals[:i]]
            if dup:
                raise ConfigError(source, f"grid.{k}", f"value {format_value(dup[0])} is listed twice")
        keys = list(spec.grid)
        for combo in itertools.product(*(spec.grid[k] for k in keys)):
            points.append(dict(zip(keys, combo)))
            where.append({k: f"grid.{k}" for k in keys})
    else:
        keys = []
        for i, p in enumerate(spec.points):
            for k in p:
                if k not in keys:
                    keys.append(k)
            if p in points:
                raise ConfigError(source, f"points.{i}", f"repeats point {points.index(p)}")
            points.append(dict(p))
            where.append({k: f"points.{i}.{k}" for k in p})
    for k in list(keys) + list(spec.fixed):
        if not isinstance(k, str) or not _KEY.match(k):
            at = f"grid.{k}" if spec.grid is not None and k in keys else ("set" if k in spec.fixed else "points")
            raise ConfigError(source, at, f"{k!r} is not a dotted config key like time.cfl")
        if k in COLUMNS:
            raise ConfigError(source, f"grid.{k}", f"{k!r} clashes with a column of sweep.csv")
    if "base" in spec.fixed:
        raise ConfigError(source, "set.base", "use the top-level key base")
    return keys, points, where


def point_slugs(points: list[dict[str, Any]]) -> list[str]:
    """Each point's folder name (:func:`slug`); distinct values that print alike (0.1 and "0.1") get a digest."""
    slugs = [slug(p) for p in points]
    for i, s in enumerate(slugs):
        if slugs.count(s) > 1:
            slugs[i] = f"{s}-{digest(points[i])[:8]}"
    return slugs

