"""Reports of a sweep folder: what each setting costs and how accurate it is.

From ``sweep.csv`` (see :mod:`sphrun.sweep`), :func:`report_sweep` writes into
the sweep folder:

* ``sweep_error_wall.png``: error vs wall time, log-log, every point labelled
  by its settings, the Pareto front (no other point is both faster and more
  accurate) marked;
* ``sweep_convergence.png``: error vs resolution (``particles.spacing``, or
  the particle count if the spacing is not varied) with the least-squares
  convergence order, one line per combination of the other settings;
* ``sweep_cost.png``: time per particle-step vs particle count (cost scaling);
* ``sweep.md`` and a self-contained ``sweep.html`` (images inlined): the
  points, the Pareto set with cost and error, the convergence orders and, with
  ``tolerance``, the cheapest setting whose error is within it.

A figure that does not apply (no metric, one resolution) is replaced by a note.
Repeats of a point are averaged: wall time is the mean over its completed runs.
"""

from __future__ import annotations

import csv
import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .errors import SphrunError
from .fits import convergence_order
from .pages import data_uri, html_page, html_table, md_table
from .plotting import pyplot
from .sweep import label, read_csv

SPACING = "particles.spacing"


@dataclass
class SweepPoint:
    """A point of a sweep with its repeats folded together."""

    point: int
    values: dict[str, Any]
    runs: int
    completed: int
    statuses: list[str]
    wall_time: float            # mean over completed runs [s], the engine's compile excluded
    wall_std: float
    error: float                # mean over completed runs (NaN: none, or no metric)
    tolerance: float
    particles: int
    dimension: int
    steps: float
    us_per_particle_step: float  # 1e6 / particle-steps per second, mean over completed runs

    @property
    def label(self) -> str:
        return label(self.values) or "(base)"

    @property
    def ok(self) -> bool:
        """Every repeat completed, with a usable (finite, non-negative) error."""
        return self.completed == self.runs and math.isfinite(self.error) and self.error >= 0


@dataclass
class ConvergenceFit:
    group: str                  # the other settings of the line ("" if none)
    x_key: str                  # particles.spacing or particles
    order: float                # error ~ x^order for spacing; for particles: order in dx = -D * slope
    slope: float                # d log(error) / d log(x)
    points: int
    intercept: float = math.nan  # log(error) at x = 1 on the fitted line


@dataclass
class SweepReport:
    folder: Path
    name: str
    keys: list[str]
    points: list[SweepPoint]
    pareto: list[SweepPoint]
    fits: list[ConvergenceFit]
    tolerance: Optional[float]
    cheapest: Optional[SweepPoint]
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)


# ----------------------------------------------------------------------------- analysis
def _compile_time(row: dict[str, str]) -> float:
    """The compile time a run reported (0 where the table has none)."""
    t = _num(row.get("compile_time", ""))
    return t if math.isfinite(t) and t > 0 else 0.0


def pareto_front(cost, error) -> np.ndarray:
    """Mask of the non-dominated points: no other point has cost <= and error <= with one strictly less.

    NaN entries are never on the front."""
    c = np.asarray(cost, float)
    e = np.asarray(error, float)
    good = np.isfinite(c) & np.isfinite(e)
    mask = np.zeros(len(c), bool)
    for i in np.flatnonzero(good):
        dominated = good & (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        mask[i] = not dominated.any()
    return mask


def cheapest_within(points: list[SweepPoint], tolerance: float) -> Optional[SweepPoint]:
    """The point with the lowest mean wall time whose error is at most ``tolerance`` (None if none)."""
    ok = [p for p in points if p.ok and p.error <= tolerance and math.isfinite(p.wall_time)]
    return min(ok, key=lambda p: (p.wall_time, p.point)) if ok else None


def _num(s: str) -> float:
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def _value(s: str) -> Any:
    """A varied value from the CSV: a number if it reads as one, else the text."""
    if s == "":
        return None
    try:
        f = float(s)
    except ValueError:
        return s
    return int(f) if f.is_integer() and "." not in s and "e" not in s.lower() else f


def _bad_row(r: dict, keys: list[str]) -> Optional[str]:
    """Why a sweep.csv row cannot be used (a missing cell, a point that is not a whole
    number, a status that is not one sphrun writes), or None."""
    missing = [c for c in ("point", "status", *keys) if r.get(c) is None]
    if missing or None in r:
        return f"{'missing ' + ', '.join(missing) if missing else 'more cells than columns'}"
    if not r["point"].isdigit():
        return f"point {r['point']!r} is not a whole number"
    if r["status"] not in STATUSES:
        return f"status {r['status']!r} is not one of {', '.join(STATUSES)}"
    return None


#: the statuses a sweep writes in its rows
STATUSES = ("pending", "running", "completed", "stopped", "unstable", "failed", "interrupted")


def load_points(folder: Path, bad: Optional[list[str]] = None) -> tuple[list[str], list[SweepPoint]]:
    """Varied keys and the points of a sweep folder's sweep.csv.  Rows that cannot
    be used are left out, each described in ``bad`` ("line N: why")."""
    path = Path(folder) / "sweep.csv"
    if not path.is_file():
        raise SphrunError(f"{folder}: no sweep.csv here")
    try:
        keys, rows = read_csv(path)
    except (OSError, UnicodeError, csv.Error) as exc:
        raise SphrunError(f"{path}: cannot read the sweep table ({exc})") from None
    if not rows or "point" not in rows[0]:
        raise SphrunError(f"{path}: not a sweep table (no rows, or no point column)")
    by: dict[int, list[dict[str, str]]] = {}
    for line, r in enumerate(rows, start=2):
        why = _bad_row(r, keys)
        if why is not None:
            if bad is not None:
                bad.append(f"line {line}: {why}")
            continue
        by.setdefault(int(r["point"]), []).append(r)
    if not by:
        raise SphrunError(f"{path}: no row of the sweep table can be read"
                          + (f" ({bad[0]})" if bad else ""))
    points = []
    for p, rs in sorted(by.items()):
        done = [r for r in rs if r["status"] in ("completed", "stopped")]  # stopped: at the sweep's max_steps
        # a run's cost: its wall time without the engine's compile (each variant compiles once and
        # then loads from the cache, so the first run of a variant would otherwise look slow)
        walls = [_num(r["wall_time"]) - _compile_time(r) for r in done]
        errs = [e for e in (_num(r["error"]) for r in done) if math.isfinite(e)]
        psps = [_num(r["particle_steps_per_second"]) for r in done]
        psps = [x for x in psps if math.isfinite(x) and x > 0]
        points.append(SweepPoint(
            point=p, values={k: _value(rs[0][k]) for k in keys if rs[0][k] != ""}, runs=len(rs), completed=len(done),
            statuses=[r["status"] for r in rs], wall_time=float(np.mean(walls)) if walls else math.nan,
            wall_std=float(np.std(walls)) if walls else math.nan,
            error=float(np.mean(errs)) if errs and len(errs) == len(done) else math.nan,
            tolerance=_num(rs[0]["tolerance"]), particles=int(_num(rs[0]["particles"]) or 0),
            dimension=int(_num(rs[0]["dimension"]) or 0),
            steps=float(np.mean([_num(r["steps"]) for r in done])) if done else math.nan,
            us_per_particle_step=float(np.mean([1e6 / x for x in psps])) if psps else math.nan))
    return keys, points


def _groups(keys: list[str], x_key: str, points: list[SweepPoint]) -> dict[str, list[SweepPoint]]:
    """Points with a positive error, by the settings other than the resolution (one line each)."""
    others = [k for k in keys if k != SPACING and not (x_key == "particles" and k == "base")]
    out: dict[str, list[SweepPoint]] = {}
    for p in points:
        if p.ok and p.error > 0:
            out.setdefault(label({k: p.values[k] for k in others if k in p.values}), []).append(p)
    return out


def convergence_fits(keys: list[str], points: list[SweepPoint]) -> tuple[str, list[ConvergenceFit]]:
    """The resolution key used and one fit per combination of the other settings."""
    x_key = SPACING if SPACING in keys else "particles"

    def x_of(p):
        return p.values.get(SPACING, math.nan) if x_key == SPACING else p.particles

    fits = []
    for g, ps in _groups(keys, x_key, points).items():
        try:
            slope, intercept = convergence_order([x_of(p) for p in ps], [p.error for p in ps])
        except (ValueError, TypeError, np.linalg.LinAlgError):
            continue
        dims = {p.dimension for p in ps}
        order = slope if x_key == SPACING else (-slope * dims.pop() if len(dims) == 1 else math.nan)
        fits.append(ConvergenceFit(g, x_key, order, slope, len(ps), intercept))
    return x_key, fits


# ----------------------------------------------------------------------------- figures
def _finish(plt, fig, ax, path: Path, title: str, xlabel: str, ylabel: str, legend_size: int = 8) -> None:
    """Log-log axes, labels, grid and legend; save the figure and close it."""
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=legend_size)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_error_wall(points: list[SweepPoint], front: list[SweepPoint], path: Path, title: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ps = [p for p in points if p.ok and p.error > 0 and p.wall_time > 0]
    ax.scatter([p.wall_time for p in ps], [p.error for p in ps], color="tab:blue", s=25, zorder=2,
               label="points")
    f = sorted((p for p in front if p in ps), key=lambda p: p.wall_time)
    ax.plot([p.wall_time for p in f], [p.error for p in f], "-o", color="tab:red", mfc="none", ms=11, zorder=3,
            label="Pareto front")
    for p in ps:
        ax.annotate(p.label, (p.wall_time, p.error), textcoords="offset points", xytext=(4, 4), fontsize=6)
    _finish(plt, fig, ax, path, title, "run time [s] (compile excluded, mean over repeats)", "error")


def plot_convergence(points: list[SweepPoint], keys: list[str], x_key: str, fits: list[ConvergenceFit],
                     path: Path, title: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    fit_of = {f.group: f for f in fits}
    for g, ps in _groups(keys, x_key, points).items():
        ps = sorted(ps, key=lambda p: p.values.get(SPACING, 0) if x_key == SPACING else p.particles)
        x = [p.values.get(SPACING) if x_key == SPACING else p.particles for p in ps]
        y = [p.error for p in ps]
        f = fit_of.get(g)
        name = (g or "error") + (f" (order {f.order:.2f})" if f is not None and math.isfinite(f.order) else "")
        line = ax.plot(x, y, "o", label=name)[0]
        if f is not None:
            xs = np.array([min(x), max(x)], float)
            ax.plot(xs, math.exp(f.intercept) * xs ** f.slope, "--", color=line.get_color(), lw=1)
    _finish(plt, fig, ax, path, title, f"{SPACING} [m]" if x_key == SPACING else "particles", "error",
            legend_size=7)


def plot_cost(points: list[SweepPoint], path: Path, title: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for dim in sorted({p.dimension for p in points}):
        ps = sorted((p for p in points if p.dimension == dim and math.isfinite(p.us_per_particle_step)),
                    key=lambda p: p.particles)
        if ps:
            ax.plot([p.particles for p in ps], [p.us_per_particle_step for p in ps], "o-", label=f"{dim}D")
    _finish(plt, fig, ax, path, title, "particles", "time per particle-step [us] (run loop, no set-up)")


# ----------------------------------------------------------------------------- report
def _g(x: float, fmt: str = ".4g") -> str:
    return format(x, fmt) if isinstance(x, (int, float)) and math.isfinite(x) else "-"


def _status(p: SweepPoint) -> str:
    kinds = sorted(set(p.statuses))
    return ", ".join(f"{p.statuses.count(s)} {s}" for s in kinds) if len(kinds) > 1 or p.runs > 1 else kinds[0]


POINT_COLUMNS = ("settings", "runs", "status", "particles", "steps", "run [s]", "us/particle-step", "error")
PARETO_COLUMNS = ("settings", "run [s]", "error", "particles", "steps")


def _point_row(p: SweepPoint) -> list[str]:
    wall = _g(p.wall_time, ".3g") + (f" ± {p.wall_std:.2g}" if p.completed > 1 else "")
    return [p.label, str(p.runs), _status(p), f"{p.particles:,}", _g(p.steps, ".0f"), wall,
            _g(p.us_per_particle_step, ".3g"), _g(p.error)]


def _pareto_row(p: SweepPoint) -> list[str]:
    return [p.label, _g(p.wall_time, ".3g"), _g(p.error), f"{p.particles:,}", _g(p.steps, ".0f")]


_CSS = "table{margin:1em 0}td:first-child{text-align:left}.note{color:#666}"  # after sphrun.pages.CSS


def tolerance_line(rep: SweepReport) -> Optional[str]:
    if rep.tolerance is None:
        return None
    if rep.cheapest is None:
        return f"No setting meets error <= {rep.tolerance:g}."
    c = rep.cheapest
    return (f"Cheapest setting with error <= {rep.tolerance:g}: {c.label} "
            f"(wall {c.wall_time:.3g} s, error {c.error:.4g}).")


def report_sweep(folder: str | Path, tolerance: Optional[float] = None) -> SweepReport:
    """Write the figures, sweep.md and sweep.html of a sweep folder."""
    folder = Path(folder)
    bad: list[str] = []
    keys, points = load_points(folder, bad)
    meta = {}
    try:
        meta = json.loads((folder / "sweep.json").read_text())
    except (OSError, ValueError):
        pass
    name = meta.get("name") or folder.name
    notes: list[str] = []
    if bad:
        notes.append(f"{len(bad)} row(s) of sweep.csv left out: " + "; ".join(bad[:5])
                     + (f"; and {len(bad) - 5} more" if len(bad) > 5 else "") + ".")
    have_error = any(p.ok for p in points)
    front: list[SweepPoint] = []
    if have_error:
        mask = pareto_front([p.wall_time for p in points], [p.error if p.ok else math.nan for p in points])
        front = sorted((p for p, m in zip(points, mask) if m), key=lambda p: p.wall_time)
    rep = SweepReport(folder, name, keys, points, front, [], tolerance,
                      cheapest_within(points, tolerance) if tolerance is not None else None, notes)
    figures: list[tuple[str, Path]] = []
    if not have_error:
        why = "this sweep has no metric" if not meta.get("metric") and not any(
            math.isfinite(p.error) for p in points) else "no point completed with a finite error"
        notes.append(f"Error figures skipped: {why}.")
    else:
        pos = [p for p in front if p.error > 0 and p.wall_time > 0]
        if pos:
            path = folder / "sweep_error_wall.png"
            plot_error_wall(points, front, path, f"{name}: error vs wall time")
            figures.append(("Error vs run time, compile excluded (Pareto front in red)", path))
        else:
            notes.append("Error vs wall time skipped: no positive errors to plot on log axes.")
        x_key, rep.fits = convergence_fits(keys, points)
        if rep.fits:
            path = folder / "sweep_convergence.png"
            plot_convergence(points, keys, x_key, rep.fits, path, f"{name}: error vs resolution")
            figures.append(("Error vs resolution (dashed: least-squares fit)", path))
        else:
            notes.append(f"Convergence figure skipped: errors at fewer than two values of {x_key} "
                         "for every combination of the other settings.")
    if any(math.isfinite(p.us_per_particle_step) for p in points):
        path = folder / "sweep_cost.png"
        plot_cost(points, path, f"{name}: cost scaling")
        figures.append(("Time per particle-step vs particle count", path))
    else:
        notes.append("Cost figure skipped: no run completed any steps.")

    counts: dict[str, int] = {}
    for p in points:
        for s in p.statuses:
            counts[s] = counts.get(s, 0) + 1
    summary = (f"{sum(counts.values())} runs at {len(points)} points (" +
               ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + "); varied: " + (", ".join(keys) or "-") +
               (f"; metric: {meta['metric']}" if meta.get("metric") else ""))
    tol = tolerance_line(rep)
    fit_rows = [[f.group or "(all)", f.x_key, _g(f.order, ".2f"), _g(f.slope, ".3f"), str(f.points)] for f in rep.fits]
    fit_cols = ("other settings", "resolution", "order (in dx)", "slope", "points")

    md = [f"# Sweep {name}", ""]
    if meta.get("description"):
        md += [meta["description"], ""]
    md += [summary, ""]
    if tol:
        md += [f"**{tol}**", ""]
    if front:
        md += ["## Pareto set (no other point is both faster and more accurate)", ""]
        md += md_table(PARETO_COLUMNS, [_pareto_row(p) for p in front]) + [""]
    if rep.fits:
        md += ["## Convergence order", ""] + md_table(fit_cols, fit_rows) + [""]
    md += ["## Figures", ""]
    md += [f"![{t}]({p.name})" for t, p in figures] + [""] + [f"*{n}*" for n in notes] + [""]
    md += ["## All points", ""] + md_table(POINT_COLUMNS, [_point_row(p) for p in points]) + [""]
    (folder / "sweep.md").write_text("\n".join(md))

    body = [f"<h1>Sweep {html.escape(name)}</h1>"]
    if meta.get("description"):
        body.append(f"<p>{html.escape(meta['description'])}</p>")
    body.append(f"<p>{html.escape(summary)}</p>")
    if tol:
        body.append(f"<p><b>{html.escape(tol)}</b></p>")
    if front:
        body += ["<h2>Pareto set</h2>", html_table(PARETO_COLUMNS, [_pareto_row(p) for p in front])]
    if rep.fits:
        body += ["<h2>Convergence order</h2>", html_table(fit_cols, fit_rows)]
    body.append("<h2>Figures</h2>")
    for t, p in figures:
        body.append(f'<h3>{html.escape(t)}</h3><img alt="{html.escape(t)}" src="{data_uri(p)}">')
    body += [f'<p class="note">{html.escape(n)}</p>' for n in notes]
    body += ["<h2>All points</h2>", html_table(POINT_COLUMNS, [_point_row(p) for p in points])]
    (folder / "sweep.html").write_text(html_page(name, body, _CSS))
    rep.files = [p for _, p in figures] + [folder / "sweep.md", folder / "sweep.html"]
    return rep


def print_sweep_report(rep: SweepReport, console) -> None:
    """What ``sphrun report SWEEP_DIR`` prints."""
    console.print(f"sweep {rep.name}: {len(rep.points)} points" +
                  (f", Pareto set of {len(rep.pareto)}:" if rep.pareto else ""))
    for p in rep.pareto:
        console.print(f"  {p.label:50s} wall {p.wall_time:8.3g} s  error {p.error:.4g}")
    for f in rep.fits:
        console.print(f"  convergence order {f.order:.2f} vs {f.x_key}" + (f" at {f.group}" if f.group else ""))
    tol = tolerance_line(rep)
    if tol:
        console.print(tol)
    for n in rep.notes:
        console.print(f"  note: {n}")
    console.print(f"report: {rep.folder / 'sweep.html'}")
