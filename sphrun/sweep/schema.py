"""The sweep file: its schema, and loading it into the runs of a sweep.

:func:`load_sweep` reads the file, checks it against :class:`SweepFile`,
expands its points (:mod:`sphrun.sweep.points`) and resolves and validates
every run's config before anything runs; a bad file is a one-line
:class:`ConfigError` naming the sweep key.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from ..config import NAME_MAX, folder_name
from ..errors import SWEEP_WORDING, ConfigError, read_yaml, schema_error
from .points import digest, expand, point_slugs, resolve_config


class SweepFile(BaseModel):
    """The sweep file's schema; unknown keys are errors, nothing is coerced (``repeat: true`` is not 1)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, strict=True)

    name: Optional[str] = Field(None, description="sweep folder name; default: the file name")
    description: str = ""
    base: str = Field(..., description="the scene file every run starts from, relative to the sweep file")
    grid: Optional[dict[str, list[Any]]] = Field(None, description="dotted key -> values; cartesian product")
    points: Optional[list[dict[str, Any]]] = Field(None, description="explicit points: dotted key -> value")
    fixed: dict[str, Any] = Field(default_factory=dict, alias="set", description="overrides for every run")
    metric: Optional[str] = Field(None, description='a case of sphrun.validation, or "package.module:function"')
    repeat: int = Field(1, ge=1, le=1000, description="runs of each point")
    max_steps: Optional[int] = Field(None, ge=1, description="cap on steps per run")

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        if v is not None and (not re.fullmatch(r"[A-Za-z0-9_.\-]+", v) or v in (".", "..")
                              or len(v) > NAME_MAX):
            raise ValueError(f"must be a single folder name (letters, digits, _ . -; not . or ..), got {v!r}")
        return v

    @field_validator("grid", "points")
    @classmethod
    def _not_empty(cls, v, info):
        if v is not None and not v:
            raise ValueError("must name at least one key" if info.field_name == "grid" else
                             "must hold at least one point")
        return v


@dataclass
class SweepRun:
    """One run of a sweep: a point (its varied values) and a repeat index."""

    index: int                  # position in the sweep (CSV row order)
    point: int                  # point index
    rep: int
    values: dict[str, Any]      # the varied settings of the point (may include "base")
    slug: str                   # the point's folder name, stable and filesystem-safe
    base: Path
    overrides: dict[str, Any]   # set + values, without "base"
    config: dict[str, Any]      # the resolved config (every default filled in)
    key: str                    # hash of what determines the run's result: config, metric, max_steps
    particles: int
    dimension: int

    @property
    def folder(self) -> str:
        return f"{self.slug}/rep{self.rep}"


@dataclass
class Sweep:
    """A loaded sweep: its file, its varied keys and every run, in CSV row order."""

    path: Path
    name: str
    spec: SweepFile
    keys: list[str]             # varied keys, in order (CSV columns)
    runs: list[SweepRun]

    @property
    def metric(self) -> Optional[str]:
        return self.spec.metric

    @property
    def search_path(self) -> list[str]:
        """Folders where a "module:function" metric is looked for if it is not importable as it is."""
        return [str(self.path.resolve().parent), os.getcwd()]


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file, expand it into runs and validate every run's config.

    Any problem is a :class:`ConfigError` naming the sweep file, the sweep key
    (``grid.time.cfl``, ``points.2.kernel.hdx``, ``set.output.frames``) and the point."""
    path = Path(path)
    source = str(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(source, "(top level)", "must be a mapping of keys")
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as exc:
        raise schema_error(source, exc, SweepFile, wording=SWEEP_WORDING) from None
    if (spec.grid is None) == (spec.points is None):
        raise ConfigError(source, "grid", "give exactly one of grid (a cartesian product) or points (a list)")

    keys, points, where = expand(source, spec)
    slugs = point_slugs(points)
    here = path.resolve().parent
    runs: list[SweepRun] = []
    for i, (values, origin) in enumerate(zip(points, where)):
        base_name = values.get("base", spec.base)
        if not isinstance(base_name, str):
            raise ConfigError(source, origin.get("base", "base"), f"must be a file name, got {base_name!r}")
        base = (here / base_name).resolve() if not Path(base_name).is_absolute() else Path(base_name)
        overrides = {**spec.fixed, **{k: v for k, v in values.items() if k != "base"}}
        cfg = resolve_config(source, base, overrides, values, origin, spec, slugs[i])
        cfg_dict = cfg.model_dump(mode="json")
        from ..scenes import count_particles

        key = digest({"config": cfg_dict, "metric": spec.metric, "max_steps": spec.max_steps})[:16]
        for rep in range(spec.repeat):
            runs.append(SweepRun(index=len(runs), point=i, rep=rep, values=values, slug=slugs[i], base=base,
                                 overrides=overrides, config=cfg_dict, key=key,
                                 particles=count_particles(cfg), dimension=cfg.dimension))
    return Sweep(path=path, name=spec.name or folder_name(path.stem), spec=spec, keys=keys, runs=runs)
