"""Stability maps: where a scene stays stable as its settings vary.

``stability_map`` runs a scene at every point of a grid over dotted config
keys (``time.cfl``, ``particles.spacing``, ``material.eos.gamma``, ...), one
run folder per point, and records for each: the verdict (stable / unstable,
by the rules of :mod:`sphrun.verdict`, judged from the run summary), the
reason and time of failure, the max CFL number and the energy drift.  It
writes ``stability.csv`` and ``stability.png`` (the map) into the output folder.
A run that fails is a data point, never an error.
"""

from __future__ import annotations

import csv
import itertools
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Optional

from .config import load_config
from .errors import SphrunError
from .plotting import pyplot
from .runner import run
from .safe_yaml import YamlRefused, parse as parse_yaml
from .verdict import checks, failures, is_stable


@dataclass
class Point:
    values: dict[str, Any]
    status: str
    stable: bool
    reason: str
    failed_time: Optional[float]
    steps: int
    max_cfl: float
    energy_drift: float
    max_density_deviation: float
    wall_time: float


def parse_vary(items: list[str]) -> dict[str, list[Any]]:
    """``["time.cfl=0.1,0.5", "kernel.hdx=1.2,1.5"]`` -> {key: [values]} (values parsed as YAML)."""
    out: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise SphrunError(f"--vary {item}: expected KEY=V1,V2,... e.g. time.cfl=0.1,0.5,1")
        key, vals = item.split("=", 1)
        try:
            values = [parse_yaml(v) for v in vals.split(",") if v.strip()]
        except YamlRefused as exc:
            raise SphrunError(f"--vary {item}: value refused: {exc.message}") from None
        if not values:
            raise SphrunError(f"--vary {item}: no values")
        out[key.strip()] = values
    if not out:
        raise SphrunError("give at least one --vary KEY=V1,V2,...")
    return out


def _folder(values: dict[str, Any]) -> str:
    return re.sub(r"[^A-Za-z0-9_.=,\-]", "_", ",".join(f"{k}={v}" for k, v in values.items()))


def stability_map(config: Path, vary: dict[str, list[Any]], out: Path, *, max_steps: Optional[int] = None,
                  overrides: Optional[dict[str, Any]] = None,
                  on_point: Optional[Callable[[Point], None]] = None) -> list[Point]:
    """Run the grid and return its points (also written as CSV and a map)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = list(vary)
    points = []
    for combo in itertools.product(*(vary[k] for k in keys)):
        values = dict(zip(keys, combo))
        cfg = load_config(config, {**(overrides or {}), **values})  # a bad value is a bad input: raise
        res = run(cfg, out / _folder(values), overwrite=True, max_steps=max_steps, source=str(config),
                  config_path=config)
        # a run the map's step cap stopped is judged on the steps it took, as one that reached its end
        finished = res.status in ("completed", "stopped")
        judged = checks(cfg, status="completed" if finished else res.status, max_cfl=res.max_cfl,
                        energy_drift=res.energy_drift, max_density_deviation=res.max_density_deviation)
        stable = is_stable(judged)
        reason = res.reason if not finished else (
            "" if stable else "completed, but " + ", ".join(failures(judged)))
        p = Point(values=values, status=res.status, stable=stable, reason=reason, failed_time=res.failed_time,
                  steps=res.steps, max_cfl=res.max_cfl, energy_drift=res.energy_drift,
                  max_density_deviation=res.max_density_deviation, wall_time=res.wall_time)
        points.append(p)
        if on_point is not None:
            on_point(p)
    _write_csv(points, keys, out / "stability.csv")
    plot_map(points, keys, out / "stability.png", title=f"stability of {config.name}")
    return points


def _write_csv(points: list[Point], keys: list[str], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys + ["status", "stable", "reason", "failed_time", "steps", "max_cfl", "energy_drift",
                           "max_density_deviation", "wall_time"])
        for p in points:
            d = asdict(p)
            w.writerow([p.values[k] for k in keys] + [d[c] for c in ("status", "stable", "reason", "failed_time",
                                                                     "steps", "max_cfl", "energy_drift",
                                                                     "max_density_deviation", "wall_time")])


def first_unstable(points: list[Point], key: str) -> Optional[Any]:
    """Smallest value of ``key`` at which some point is unstable (None if all stable)."""
    bad = [p.values[key] for p in points if not p.stable]
    return min(bad) if bad else None


def _short(reason: str) -> str:
    for word, label in (("non-finite", "NaN/inf"), ("CFL", "CFL > bound"), ("domain", "left domain"),
                        ("energy", "energy grew"), ("density", "density")):
        if word in reason:
            return label
    return reason[:16]


def plot_map(points: list[Point], keys: list[str], path: Path, title: str = "") -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    xs = sorted({p.values[keys[0]] for p in points}, key=float)
    ys = sorted({p.values[keys[1]] for p in points}, key=float) if len(keys) > 1 else [None]
    for p in points:
        i = xs.index(p.values[keys[0]])
        j = ys.index(p.values[keys[1]]) if len(keys) > 1 else 0
        ax.scatter(i, j, s=500, marker="s", color="tab:green" if p.stable else "tab:red")
        label = "stable" if p.stable else (_short(p.reason) +
                                          (f"\nt={p.failed_time:.3g}s" if p.failed_time is not None else ""))
        ax.annotate(f"{label}\nCFL {p.max_cfl:.2g}", (i, j), textcoords="offset points", xytext=(0, 16),
                    ha="center", fontsize=6)
    ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    ax.set_xlabel(keys[0])
    if len(keys) > 1:
        ax.set_yticks(range(len(ys)), [str(y) for y in ys])
        ax.set_ylabel(keys[1])
        ax.set_ylim(-0.5, len(ys) - 0.3)
    else:
        ax.set_yticks([])
        ax.set_ylim(-0.5, 0.8)
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_title(f"{title} (green: stable, red: unstable)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
