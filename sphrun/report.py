"""Reports on finished runs: figures, metrics, stability verdicts, Markdown and HTML.

For each run folder (one holding ``trajectory.h5``) :func:`report_run` writes

* ``snapshots.png``: initial, middle and final state, coloured by speed (or pressure, density), with the
  container drawn (3D: a perspective view and a side projection x-z),
* ``timeseries.png``: kinetic, thermal, potential and total energy; the CFL
  number u_max dt/dx with its bound; max |rho - rho0|/rho0; dt coloured by its
  limiting criterion; particles inside the container and escaped,
* ``probes.png`` for a run with probes: each probe's series against time,
* ``report.md`` and a self-contained ``report.html`` (images inlined) with the
  metrics table and the stability verdict,
* ``player.html``: the frames in an interactive, offline viewer (:mod:`sphrun.player`),
* ``animation.gif`` on request.

:func:`write_index` writes ``index.md`` and ``index.html`` with one row per run.

The stability verdict and its rules are those of :mod:`sphrun.verdict`.  The
metrics read every particle of every frame, one frame at a time; the figures
draw at most :data:`MAX_PLOT_POINTS` particles (1 in k, as their titles say).
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import config as C  # noqa: E402
from . import layout as L  # noqa: E402
from .boundaries import build_walls  # noqa: E402
from .errors import SphrunError  # noqa: E402
from .io import Trajectory, load  # noqa: E402
from .pages import data_uri, html_page, html_table, link, md_table  # noqa: E402
from .verdict import DENSITY_DEV_MAX, ENERGY_GROWTH_MAX, VERDICT_RULES, energy_drift  # noqa: E402, F401
from .verdict import checks as verdict_checks, is_stable, verdict  # noqa: E402


@dataclass
class RunMetrics:
    name: str
    path: Path
    description: str
    dimension: int
    particles: int
    steps: int
    end_time: float
    status: str
    max_cfl: float
    cfl_bound: float
    energy_drift: float
    max_density_deviation: float
    escaped: int
    finite: bool
    wall_time: float
    particle_steps_per_second: float
    checks: dict[str, bool] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        return is_stable(self.checks)

    @property
    def verdict(self) -> str:
        return verdict(self.checks)


# ------------------------------------------------------------------ helpers
def container_box(cfg: C.SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """The container: the first box boundary, else the domain."""
    for b in cfg.boundaries:
        if isinstance(b, C.BoxBoundary):
            return np.asarray(b.lo, float), np.asarray(b.hi, float)
    return np.asarray(cfg.domain.lo, float), np.asarray(cfg.domain.hi, float)


#: the most particles a figure draws: a larger run is drawn every k-th particle (the
#: figure says so); its metrics still look at every particle of every frame
MAX_PLOT_POINTS = 200_000


@dataclass
class FrameScan:
    """What the metrics need from every particle of every frame, read one frame at
    a time (a 10^6-particle run's frames need not fit in memory)."""

    inside: np.ndarray  # [frames] particles inside the container
    finite: bool        # every field of every frame finite


def _inside(x: np.ndarray, cfg: C.SceneConfig) -> int:
    """How many of the positions x ([N][D]) are inside the container."""
    lo, hi = container_box(cfg)
    tol = 1e-9 * float(np.max(hi - lo))
    return int(np.count_nonzero(np.all((x >= lo - tol) & (x <= hi + tol), axis=1)))


def scan_frames(tr: Trajectory, cfg: C.SceneConfig) -> FrameScan:
    inside = np.zeros(len(tr.time), dtype=np.int64)
    finite = True
    for k in range(len(tr.time)):
        x = tr.position[k]
        inside[k] = _inside(x, cfg)
        finite = finite and bool(np.all(np.isfinite(x)))
        for name, v in tr.fields.items():
            if finite and name != "position":
                finite = bool(np.all(np.isfinite(v[k])))
    return FrameScan(inside, finite)


def inside_counts(tr: Trajectory, cfg: C.SceneConfig) -> np.ndarray:
    """Particles inside the container, per frame (positions only, one frame at a time)."""
    return np.array([_inside(tr.position[k], cfg) for k in range(len(tr.time))], dtype=np.int64)


def plot_stride(n: int) -> int:
    """Every how many particles a figure draws (1 up to :data:`MAX_PLOT_POINTS`)."""
    return max(1, -(-int(n) // MAX_PLOT_POINTS))


def metrics(tr: Trajectory, cfg: Optional[C.SceneConfig] = None, scan: Optional[FrameScan] = None) -> RunMetrics:
    cfg = cfg or tr.scene()
    ob = tr.observables
    scan = scan or scan_frames(tr, cfg)
    finite, inside = scan.finite, scan.inside
    max_cfl = float(np.max(ob["cfl"])) if len(ob["cfl"]) else 0.0
    drift = energy_drift(ob["kinetic_energy"], ob["thermal_energy"], ob["potential_energy"])[0]
    rdev = float(np.max(ob["max_density_deviation"]))
    escaped = int(tr.n - inside[-1])
    checks = verdict_checks(cfg, status=tr.status, max_cfl=max_cfl, energy_drift=drift,
                            max_density_deviation=rdev, finite=finite, escaped=escaped)
    return RunMetrics(
        name=cfg.name or tr.path.parent.name, path=tr.path.parent, description=cfg.description,
        dimension=cfg.dimension, particles=tr.n, steps=int(ob["step"][-1]), end_time=float(ob["time"][-1]),
        status=tr.status, max_cfl=max_cfl, cfl_bound=cfg.checks.cfl_max, energy_drift=drift,
        max_density_deviation=rdev, escaped=escaped, finite=finite,
        wall_time=float(tr.summary.get("wall_time", float("nan"))),
        particle_steps_per_second=float(tr.summary.get("particle_steps_per_second", float("nan"))),
        checks=checks,
    )


def energy_note(cfg: C.SceneConfig) -> str:
    """What the energy drift counts, and where this scene loses energy by design."""
    thermal = "internal energy" if isinstance(cfg.material.eos, C.IdealGas) else "elastic (Tait) energy"
    losses = []
    inelastic = [b for b in cfg.boundaries if b.response.restitution < 1 or b.response.friction > 0]
    if inelastic:
        r = sorted({b.response.restitution for b in inelastic})
        fr = sorted({b.response.friction for b in inelastic})
        names = [b.kind for b in inelastic]
        kinds = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
        losses.append(f"its {kinds} walls (restitution {', '.join(f'{x:g}' for x in r)}, friction "
                      f"{', '.join(f'{x:g}' for x in fr)}) take kinetic energy at each bounce")
    if not isinstance(cfg.material.eos, C.IdealGas):
        ph = cfg.physics
        if ph.artificial_viscosity is not None or ph.viscosity is not None:
            losses.append("viscosity dissipates kinetic energy as heat, which a Tait fluid does not track")
        if ph.density_diffusion is not None:
            losses.append("density diffusion changes the elastic energy")
    text = (f"Energy drift = (E_end - E_0) / max(|E_0|, max E_kin), E = kinetic + {thermal} + potential "
            "(gravity). ")
    return text + ("Energy leaves this scene by design: " + "; ".join(losses) + ", so a loss is expected "
                   "and only growth fails the verdict." if losses
                   else "Nothing in this scene removes energy: a drift is the scheme's error.")


# ------------------------------------------------------------------ geometry
def _box_edges(lo, hi):
    """The 12 edges of a 3D box as pairs of points."""
    corners = np.array([[lo[0] if i & 1 == 0 else hi[0], lo[1] if i & 2 == 0 else hi[1],
                         lo[2] if i & 4 == 0 else hi[2]] for i in range(8)])
    edges = []
    for i in range(8):
        for b in (1, 2, 4):
            j = i | b
            if j != i:
                edges.append((corners[i], corners[j]))
    return edges


def _draw_geometry_2d(ax, cfg, walls, axes=(0, 1)):
    lo, hi = container_box(cfg)
    a, b = axes
    ax.add_patch(plt.Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], fill=False, lw=1.2, color="0.3"))
    for poly in walls.polygons():
        p = np.vstack([poly, poly[:1]]) if poly.shape[0] > 2 else poly
        ax.plot(p[:, a], p[:, b], color="0.2", lw=1.0)


def _section(poly: np.ndarray, axis: int, at: float) -> Optional[np.ndarray]:
    """Where a planar wall polygon (3D) crosses the plane x[axis] = at: a segment
    (two points), or None where it does not cross."""
    pts = []
    m = poly.shape[0]
    for i in range(m):
        p, q = poly[i], poly[(i + 1) % m]
        dp, dq = p[axis] - at, q[axis] - at
        if dp == 0:
            pts.append(p)
        elif dp * dq < 0:
            pts.append(p + (q - p) * dp / (dp - dq))
    if len(pts) < 2:
        return None
    pts = np.array(pts)
    span = np.ptp(pts, axis=0)
    k = int(np.argmax(span))  # the two extreme points along the segment
    return pts[[int(np.argmin(pts[:, k])), int(np.argmax(pts[:, k]))]]


def _draw_section_3d(ax, cfg, walls, at: float):
    """The side view's walls: their section by the plane y = at (the container box as a
    rectangle), so a funnel shows as its two slanted walls with the opening between."""
    lo, hi = container_box(cfg)
    ax.add_patch(plt.Rectangle((lo[0], lo[2]), hi[0] - lo[0], hi[2] - lo[2], fill=False, lw=1.2, color="0.3"))
    for poly in walls.polygons():
        seg = _section(poly, 1, at)
        if seg is not None:
            ax.plot(seg[:, 0], seg[:, 2], color="0.2", lw=1.2)


def _ticks_3d(ax, lo, hi):
    """Three ticks inside each axis (none at the ends, where two axes' labels meet and run together)."""
    for setter, a, b in ((ax.set_xticks, lo[0], hi[0]), (ax.set_yticks, lo[1], hi[1]), (ax.set_zticks, lo[2], hi[2])):
        setter([float(f"{v:.2g}") for v in np.linspace(a, b, 5)[1:-1]])
    ax.tick_params(labelsize=7, pad=1)


def _draw_geometry_3d(ax, cfg, walls):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    lo, hi = container_box(cfg)
    for p, q in _box_edges(lo, hi):
        ax.plot(*zip(p, q), color="0.5", lw=0.6)
    polys = walls.polygons()
    if polys:
        ax.add_collection3d(Poly3DCollection(polys, facecolor=(0.6, 0.6, 0.7, 0.18), edgecolor="0.25", lw=0.6))


# ------------------------------------------------------------------ figures
def _first_line(text: str, width: int = 110) -> str:
    line = (text or "").strip().split("\n")[0]
    return line if len(line) <= width else line[: width - 3] + "..."


def _view(tr: Trajectory, cfg: C.SceneConfig, ks: list[int], stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Axis limits: the particles of the frames shown (every ``stride``-th) and the
    container, padded by 5 %, within the domain (a dam break's 8 m domain around
    2 m of water shows the water)."""
    lo_c, hi_c = container_box(cfg)
    x = np.concatenate([tr.position[k, ::stride] for k in ks])
    lo = np.minimum(np.min(x, axis=0), lo_c)
    hi = np.maximum(np.max(x, axis=0), hi_c)
    pad = 0.05 * np.maximum(hi - lo, 1e-12)
    return (np.maximum(lo - pad, np.asarray(cfg.domain.lo)), np.minimum(hi + pad, np.asarray(cfg.domain.hi)))


def _colours(tr: Trajectory, values: np.ndarray, stride: int = 1) -> np.ndarray:
    """Scatter colours: fluid particles by ``values`` (of every ``stride``-th
    particle; NaN for boundary particles, which the colour map's 'bad' colour,
    grey, draws)."""
    v = np.array(values, dtype=float)
    v[-(-tr.fluid // stride):] = np.nan
    return v


def _frames_to_show(tr: Trajectory) -> list[int]:
    n = len(tr.time)
    return sorted({0, n // 2, n - 1})


#: what the snapshots can be coloured by, and the colour bar's label
COLOURS = {"speed": "speed |u| [m/s]", "pressure": "pressure [Pa]", "density": "density [kg/m^3]"}


def colour_values(tr: Trajectory, colour: str, k: int, stride: int = 1) -> np.ndarray:
    """The value frame ``k``'s snapshot is coloured by, for every ``stride``-th particle ([N / stride])."""
    return np.linalg.norm(tr.velocity[k, ::stride], axis=1) if colour == "speed" else tr.fields[colour][k, ::stride]


def snapshot_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path, colour: str = "speed") -> Path:
    """Initial, middle and final frames coloured by ``colour`` (:data:`COLOURS`),
    over the fluid only (boundary particles grey)."""
    walls = build_walls(cfg, str(tr.path))
    ks = _frames_to_show(tr)
    d = cfg.dimension
    stride = plot_stride(tr.n) if d > 1 else 1
    values = {k: colour_values(tr, colour, k, stride) for k in ks}
    nfluid = -(-tr.fluid // stride)
    fluid = np.concatenate([v[:nfluid] if tr.fluid else v for v in values.values()])
    if colour == "speed":
        vmin, vmax = 0.0, float(np.nanmax(fluid))
    else:  # the 1st to 99th percentile: an impact's pressure spike would wash out the rest
        vmin, vmax = (float(v) for v in np.nanpercentile(fluid, [1.0, 99.0]))
    vmax = vmax if vmax > vmin else vmin + 1.0
    lo, hi = _view(tr, cfg, ks, stride)
    speed = {k: _colours(tr, v, stride) for k, v in values.items()}
    drawn = -(-tr.n // stride)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.55")  # boundary particles grey
    if d == 3:
        lo_c, hi_c = container_box(cfg)
        y_mid = 0.5 * (lo_c[1] + hi_c[1])
        fig = plt.figure(figsize=(4.6 * len(ks), 8.0))
        fig.subplots_adjust(wspace=0.35, left=0.05, right=0.85)
        for c, k in enumerate(ks):
            ax = fig.add_subplot(2, len(ks), c + 1, projection="3d")
            x = tr.position[k, ::stride]
            sc = ax.scatter(x[:, 0], x[:, 1], x[:, 2], c=speed[k], cmap=cmap, vmin=vmin, vmax=vmax,
                            s=max(1.0, 2000.0 / drawn ** 0.8), depthshade=False, plotnonfinite=True)
            _draw_geometry_3d(ax, cfg, walls)
            ax.set_xlim(lo[0], hi[0]), ax.set_ylim(lo[1], hi[1]), ax.set_zlim(lo[2], hi[2])
            ax.set_box_aspect(hi - lo)
            ax.view_init(elev=22, azim=-60)
            _ticks_3d(ax, lo, hi)
            ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
            ax.set_title(f"t = {tr.time[k]:.3g} s (frame {k})")
            ax2 = fig.add_subplot(2, len(ks), len(ks) + c + 1)
            ax2.scatter(x[:, 0], x[:, 2], c=speed[k], cmap=cmap, vmin=vmin, vmax=vmax,
                        s=max(1.0, 2000.0 / drawn ** 0.8), plotnonfinite=True)
            _draw_section_3d(ax2, cfg, walls, y_mid)
            ax2.set_xlim(lo[0], hi[0]), ax2.set_ylim(lo[2], hi[2]), ax2.set_aspect("equal")
            ax2.set_xlabel("x [m]"), ax2.set_ylabel("z [m]")
            ax2.set_title(f"side view x-z (walls cut at y = {y_mid:.3g} m)", fontsize=9)
    elif d == 2:
        fig, axs = plt.subplots(1, len(ks), figsize=(4.5 * len(ks), 4.5), squeeze=False)
        for c, k in enumerate(ks):
            ax = axs[0, c]
            x = tr.position[k, ::stride]
            sc = ax.scatter(x[:, 0], x[:, 1], c=speed[k], cmap=cmap, vmin=vmin, vmax=vmax,
                            s=max(1.0, 3000.0 / drawn ** 0.8), plotnonfinite=True)
            _draw_geometry_2d(ax, cfg, walls)
            ax.set_xlim(lo[0], hi[0]), ax.set_ylim(lo[1], hi[1]), ax.set_aspect("equal")
            ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_title(f"t = {tr.time[k]:.3g} s")
    else:
        fig, axs = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for k in ks:
            x = tr.position[k][:, 0]
            o = np.argsort(x)
            for ax, (name, unit) in zip(axs, (("density", "kg/m^3"), ("velocity", "m/s"), ("pressure", "Pa"))):
                y = tr.fields[name][k]
                y = y[:, 0] if y.ndim == 2 else y
                ax.plot(x[o], y[o], ".-", ms=2, lw=0.8, label=f"t = {tr.time[k]:.3g} s")
                ax.set_ylabel(f"{name} [{unit}]")
        axs[0].legend()
        axs[-1].set_xlabel("x [m]")
        sc = None
    if sc is not None:
        fig.colorbar(sc, ax=fig.axes, shrink=0.6, extend="neither" if colour == "speed" else "both",
                     label=COLOURS[colour] + ("" if colour == "speed" else " (1st-99th percentile)")
                     + ("; grey: boundary particles" if tr.fluid < tr.n else ""))
    end = "" if tr.time[-1] >= cfg.time.end * (1 - 1e-9) else f" at t = {tr.time[-1]:.3g} of {cfg.time.end:g} s"
    thinned = f"; 1 in {stride} of {tr.n:,} particles drawn" if stride > 1 else ""
    fig.suptitle(f"{cfg.name} ({tr.status}{end}): {_first_line(cfg.description) or 'snapshots'}{thinned}",
                 fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def timeseries_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path, inside: Optional[np.ndarray] = None) -> Path:
    ob = tr.observables
    t = ob["time"]
    fig, axs = plt.subplots(3, 2, figsize=(12, 10))
    ax = axs[0, 0]
    ek, et, ep = ob["kinetic_energy"], ob["thermal_energy"], ob["potential_energy"]
    tot = ek + et + ep
    # changes since t = 0: a large constant thermal energy would hide everything else
    for y, lab in ((ek - ek[0], "kinetic"), (et - et[0], "thermal / elastic"), (ep - ep[0], "potential"),
                   (tot - tot[0], "total")):
        ax.plot(t, y, label=lab, lw=1.8 if lab == "total" else 1.0)
    ax.set_xlabel("t [s]"), ax.set_ylabel("E(t) - E(0) [J]")
    ax.set_title(f"energy change since t = 0 (E_total(0) = {tot[0]:.4g} J)"), ax.legend()
    ax = axs[0, 1]
    ax.semilogy(t[1:], np.maximum(ob["cfl"][1:], 1e-16), label="u_max dt / dx")
    ax.axhline(cfg.checks.cfl_max, color="r", ls="--", label=f"bound {cfg.checks.cfl_max:g}")
    ax.semilogy(t[1:], np.maximum(ob["courant"][1:], 1e-16), label="(c + u)max dt / h", alpha=0.7)
    ax.set_xlabel("t [s]"), ax.set_ylabel("CFL number"), ax.set_title("CFL number and its bound"), ax.legend()
    ax = axs[1, 0]
    ax.plot(t, 100 * ob["max_density_deviation"])
    ax.set_xlabel("t [s]"), ax.set_ylabel("max |rho - rho0| / rho0 [%]"), ax.set_title("density deviation")
    ax = axs[1, 1]
    lim = ob["dt_limit"][1:]
    for code in np.unique(lim):
        m = lim == code
        ax.semilogy(t[1:][m], ob["dt"][1:][m], ".", ms=2, label=L.LIMIT_NAMES[int(code)])
    ax.set_xlabel("t [s]"), ax.set_ylabel("dt [s]"), ax.set_title("time step, by limiting criterion")
    ax.legend(markerscale=5)
    ax = axs[2, 0]
    inside = inside_counts(tr, cfg) if inside is None else inside
    ax.plot(tr.time, inside, "o-", ms=3, label="inside the container")
    ax.plot(tr.time, tr.n - inside, "s-", ms=3, label="escaped")
    ax.set_xlabel("t [s]"), ax.set_ylabel("particles"), ax.set_title("particles inside / escaped"), ax.legend()
    ax = axs[2, 1]
    p = ob["momentum"]
    for k in range(p.shape[1]):
        ax.plot(t, p[:, k], label="xyz"[k])
    ax.set_xlabel("t [s]"), ax.set_ylabel("momentum [kg m/s]"), ax.set_title("total momentum"), ax.legend()
    fig.suptitle(f"{cfg.name}: time series ({tr.n} particles, {int(ob['step'][-1])} steps)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def probes_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Optional[Path]:
    """Each probe's series against time, one panel per probe (velocity: a line per
    component); None for a run without probes."""
    from .probes import FLUX_UNITS, UNITS as PROBE_UNITS

    series = tr.probes
    if not series:
        return None
    kinds = {p.name: p for p in cfg.probes}
    fig, axs = plt.subplots(len(series), 1, figsize=(8, 2.6 * len(series) + 0.6), sharex=True, squeeze=False)
    for ax, (name, (t, v)) in zip(axs[:, 0], series.items()):
        pr = kinds.get(name)
        quantity = pr.quantity if pr is not None else "value"
        unit = FLUX_UNITS[cfg.dimension] if quantity == "flux" else PROBE_UNITS.get(quantity, "")
        if v.ndim == 2:
            for k in range(v.shape[1]):
                ax.plot(t, v[:, k], lw=1.0, label="xyz"[k])
            ax.legend(loc="best")
        else:
            ax.plot(t, v, lw=1.0)
        where = f"at {list(pr.at)}" + (f", span {list(pr.span)} ({pr.points} points)" if pr.span else "") \
            if pr is not None else ""
        dry = "  (dry: NaN throughout)" if len(v) and np.all(np.isnan(v)) else ""
        if quantity == "flux" and len(t) > 1:  # the mass that passed: the flux's time integral
            passed = float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))  # trapezoid rule
            dry += f"; passed {passed:.4g} {unit.replace(' s-1', '')}"
        ax.set_title(f"{name}: {quantity} {where}{dry}", fontsize=9)
        ax.set_ylabel(f"{quantity} [{unit}]")
    axs[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{cfg.name}: probes (SPH interpolation of the fluid particles, sphrun.probes)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def animation(tr: Trajectory, cfg: C.SceneConfig, path: Path, fps: int = 10) -> Path:
    """A GIF of the side view (2D/3D) or of the density profile (1D), one frame per output."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    walls = build_walls(cfg, str(tr.path))
    d = cfg.dimension
    lo, hi = np.asarray(cfg.domain.lo), np.asarray(cfg.domain.hi)
    fig, ax = plt.subplots(figsize=(6, 5))
    if d == 1:
        (line,) = ax.plot(tr.position[0][:, 0], tr.density[0], ".")
        ax.set_xlabel("x [m]"), ax.set_ylabel("density [kg/m^3]")
        ax.set_ylim(0, 1.1 * max(float(np.max(tr.density[k])) for k in range(len(tr.time))))

        def update(k):
            line.set_data(tr.position[k][:, 0], tr.density[k])
            ax.set_title(f"{cfg.name}, t = {tr.time[k]:.3g} s")
            return (line,)
    else:
        b = 2 if d == 3 else 1
        stride = plot_stride(tr.n)
        speed = lambda k: np.linalg.norm(tr.velocity[k, ::stride], axis=1)  # noqa: E731
        vmax = max(float(np.max(speed(k))) for k in range(len(tr.time)))
        x0 = tr.position[0, ::stride]
        sc = ax.scatter(x0[:, 0], x0[:, b], c=speed(0), vmin=0, vmax=vmax or 1.0,
                        s=max(1.0, 2000.0 / x0.shape[0] ** 0.8))
        _draw_geometry_2d(ax, cfg, walls, axes=(0, b))
        ax.set_xlim(lo[0], hi[0]), ax.set_ylim(lo[b], hi[b]), ax.set_aspect("equal")
        ax.set_xlabel("x [m]"), ax.set_ylabel(("y" if d == 2 else "z") + " [m]")
        fig.colorbar(sc, label="speed |u| [m/s]")

        def update(k):
            sc.set_offsets(tr.position[k, ::stride][:, [0, b]])
            sc.set_array(speed(k))
            ax.set_title(f"{cfg.name}, t = {tr.time[k]:.3g} s")
            return (sc,)
    anim = FuncAnimation(fig, update, frames=len(tr.time), blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


# ------------------------------------------------------------------ documents
_CSS = ".ok{color:#070}.bad{color:#b00;font-weight:bold}"  # the verdict column

METRIC_COLUMNS = ("run", "D", "particles", "steps", "t_end [s]", "status", "max CFL", "bound",
                  "energy drift", "max |drho|/rho0", "escaped", "NaN-free", "wall [s]", "particle-steps/s",
                  "verdict")


def metric_row(m: RunMetrics) -> list[str]:
    return [m.name, str(m.dimension), f"{m.particles:,}", f"{m.steps:,}", f"{m.end_time:.4g}", m.status,
            f"{m.max_cfl:.3g}", f"{m.cfl_bound:g}", f"{m.energy_drift:+.2e}", f"{m.max_density_deviation:.2e}",
            str(m.escaped), "yes" if m.finite else "no", f"{m.wall_time:.2f}",
            f"{m.particle_steps_per_second:,.0f}", m.verdict]


def _md_table(rows: list[list[str]]) -> str:
    return "\n".join(md_table(METRIC_COLUMNS, rows))


def _html_table(rows: list[list[str]], links: Optional[list[str]] = None) -> str:
    """The metrics table: the run's name links to its report, the verdict is coloured."""
    def markup(i: int, j: int, text: str) -> str:
        if j == 0 and links:
            text = f'<a href="{html.escape(links[i])}">{text}</a>'
        if j == len(rows[i]) - 1:
            text = f'<span class="{"ok" if rows[i][j] == "stable" else "bad"}">{text}</span>'
        return text

    return html_table(METRIC_COLUMNS, rows, markup)


def _current(path: Path, source: Path) -> bool:
    """Does ``path`` exist and postdate ``source`` (a figure of this trajectory, not of an earlier run)?"""
    return path.is_file() and path.stat().st_mtime_ns >= source.stat().st_mtime_ns


@dataclass
class RunReport:
    metrics: RunMetrics
    files: list[Path]


def report_run(run_dir: str | Path, animate: bool = False, colour: str = "speed") -> RunReport:
    """Write the figures and the Markdown/HTML report of one run folder (snapshots
    coloured by ``colour``: speed, pressure or density)."""
    run_dir = Path(run_dir)
    tr = load(run_dir)
    if not len(tr.time):
        raise SphrunError(f"{run_dir}: no frame written (status {tr.status}"
                          + (f": {tr.status_reason}" if tr.status_reason else "") + ")")
    cfg = tr.scene()
    scan = scan_frames(tr, cfg)
    m = metrics(tr, cfg, scan)
    snap = snapshot_figure(tr, cfg, run_dir / "snapshots.png", colour)
    ts = timeseries_figure(tr, cfg, run_dir / "timeseries.png", scan.inside)
    pf = probes_figure(tr, cfg, run_dir / "probes.png")
    files = [snap, ts] + ([pf] if pf else [])
    gif = None
    if animate:
        gif = animation(tr, cfg, run_dir / "animation.gif")
        files.append(gif)
    elif _current(run_dir / "animation.gif", run_dir / "trajectory.h5"):
        gif = run_dir / "animation.gif"  # an earlier --animate of this trajectory: keep showing it
    note = energy_note(cfg)
    from .player import write_player

    player = write_player(tr, cfg, run_dir / "player.html")
    files.append(player)
    rules = "\n".join(f"- {'PASS' if m.checks[k] else 'FAIL'}: {v}" for k, v in VERDICT_RULES.items())
    md = [f"# {m.name}", "", m.description, "", f"Status: **{m.status}**"
          + (f" ({tr.status_reason})" if tr.status_reason else ""), "", _md_table([metric_row(m)]), "",
          note, "", f"Verdict: **{m.verdict}**", "", rules, "", "Active terms: " + "; ".join(tr.terms), "",
          "Interactive view (rotate, zoom, scrub through time, colour by field; works offline): "
          "[player.html](player.html)", "",
          "![snapshots](snapshots.png)", "", "![time series](timeseries.png)", ""]
    if pf:
        md += ["![probes](probes.png)", ""]
    if gif:
        md += ["![animation](animation.gif)", ""]
    (run_dir / "report.md").write_text("\n".join(md))
    body = [f"<h1>{html.escape(m.name)}</h1>", f"<p>{html.escape(m.description)}</p>",
            f"<p>Status: <b>{html.escape(m.status)}</b> {html.escape(tr.status_reason)}</p>",
            _html_table([metric_row(m)]), f"<p>{html.escape(note)}</p>",
            f"<p>Verdict: <b>{html.escape(m.verdict)}</b></p><ul>"]
    body += [f"<li>{'PASS' if m.checks[k] else '<b>FAIL</b>'}: {html.escape(v)}</li>" for k, v in VERDICT_RULES.items()]
    body += ["</ul>", f"<p>Active terms: {html.escape('; '.join(tr.terms))}</p>",
             '<p><a href="player.html">Interactive view</a> (rotate, zoom, scrub through time, colour by '
             "field; works offline)</p>",
             f'<img alt="snapshots" src="{data_uri(snap)}">', f'<img alt="time series" src="{data_uri(ts)}">']
    if pf:
        body.append(f'<img alt="probes" src="{data_uri(pf)}">')
    if gif:
        body.append(f'<img alt="animation" src="{data_uri(gif)}">')
    (run_dir / "report.html").write_text(html_page(m.name, body, _CSS))
    files += [run_dir / "report.md", run_dir / "report.html"]
    return RunReport(m, files)


def write_index(reports: list[RunReport], out_dir: Path, title: str = "sphrun runs",
                extra_md: str = "", maps: Optional[list[Path]] = None) -> list[Path]:
    """index.md / index.html: the metrics table of every run, and any stability maps."""
    out_dir = Path(out_dir)
    maps = [Path(m) for m in (maps or [])]
    rel = [str(link(Path(r.metrics.path).resolve(), out_dir) / "report.html") for r in reports]
    # a run by its folder (two runs of one config differ there), not by its config's name
    rows = [[str(Path(x).parent)] + metric_row(r.metrics)[1:] for r, x in zip(reports, rel)]
    md = [f"# {title}", "", extra_md, "", _md_table(rows), "", "Verdict rules:", ""]
    md += [f"- {v}" for v in VERDICT_RULES.values()]
    md += [""] + [f"- [{Path(x).parent}]({Path(x).with_suffix('.md')}): {r.metrics.name}"
                  for r, x in zip(reports, rel)]
    if maps:
        md += ["", "## Stability maps", ""]
        md += [f"![{m.parent.name}]({link(m, out_dir)})" for m in maps]
    (out_dir / "index.md").write_text("\n".join(md) + "\n")
    body = [f"<h1>{html.escape(title)}</h1>", f"<p>{html.escape(extra_md)}</p>", _html_table(rows, rel),
            "<p>Verdict rules:</p><ul>" + "".join(f"<li>{html.escape(v)}</li>" for v in VERDICT_RULES.values())
            + "</ul>"]
    if maps:
        body.append("<h2>Stability maps</h2>")
        body += [f'<h3>{html.escape(m.parent.name)}</h3><img alt="stability map" src="{data_uri(m)}">' for m in maps]
    (out_dir / "index.html").write_text(html_page(title, body, _CSS))
    return [out_dir / "index.md", out_dir / "index.html"]


def find_maps(paths: list[Path]) -> list[Path]:
    """Stability maps (stability.png beside stability.csv) under the given paths."""
    out = set()
    for p in paths:
        p = Path(p)
        if p.is_dir():
            out.update(m for m in p.rglob("stability.png") if (m.parent / "stability.csv").exists())
    return sorted(out)


def find_runs(paths: list[Path]) -> list[Path]:
    """Run folders (holding trajectory.h5) under the given paths, sorted."""
    runs = set()
    for p in paths:
        p = Path(p)
        if (p / "trajectory.h5").exists():
            runs.add(p)
        elif p.is_dir():
            runs.update(h.parent for h in p.rglob("trajectory.h5"))
    return sorted(runs)

