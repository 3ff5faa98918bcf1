"""Validation cases: scenes with known answers and the error of a run against them.

Each :class:`Case` is a config in ``configs/validation/`` plus a reference (an
exact solution or measured data), an error metric, a tolerance with where it
comes from, and a figure that overlays the run and the reference.

============  ==========================================  ===========================================
case          reference                                   error metric
============  ==========================================  ===========================================
sod_equal     Sod with equal-mass particles: exact        L1 density error over x in [-0.4, 0.4]
_mass         Riemann solution at t = 0.2                 and the pressure blip at the contact
blast_tube    Toro's test 3 (p 1000 | 0.01) at t = 0.012  L1 density error, shell density, shock
                                                          position, thermal energy > 0
sod           exact Riemann solution (Toro ch. 4,         L1 density error over x in [-0.4, 0.4]
              :mod:`sphrun.riemann`) at t = 0.2           (length-weighted mean |rho - rho_exact|);
                                                          right-hand spacing 1.5 times the left
taylor_green  u = U exp(b t) ..., b = -8 pi^2 / Re        relative error of the decay rate fitted to
                                                          ln(amplitude) over the run
hydrostatic   exact Tait profile                          relative L2 pressure error, particles more
_tank         (:func:`sphrun.eos.tait_hydrostatic_pressure`) than one spacing from the walls
dam_break     surge front of Koshizuka & Oka (1996)       mean |Z - Z_exp| / L for T <= 2.7
dam_break     wall pressure P1 of Buchner (2002), the      mean |P1 - P1_exp| for t sqrt(g/H) in
_pressure     set-up of Marrone et al. (2011)             [2, 6.45]; noise, peaks, density checks
ballistic     piecewise parabola with restitution e       max |y - y_exact| / y0 over the frames
============  ==========================================  ===========================================

:func:`measure` computes a case's error for a finished run, :func:`validate`
runs cases (or reuses finished runs with the same config) and
:func:`convergence` fits the observed order p in error ~ dx^p over a ladder of
resolutions.
"""

from __future__ import annotations

import functools
import json
import math
import time as _time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import config as C
from .errors import SphrunError
from .fits import convergence_order
from .io import Trajectory, load, read_status
from .pages import link, md_table
from .plotting import pyplot

ROOT = Path(__file__).resolve().parents[1]
from .shipped import VALIDATION_DIR as CONFIG_DIR  # noqa: E402  (the package's configs/validation)

# Koshizuka & Oka (1996), "Moving-particle semi-implicit method for fragmentation
# of incompressible fluid", Nucl. Sci. Eng. 123, 421-434: experimental surge
# front Z/L against T = t sqrt(2 g / L) for a column L x 2L, read off their
# figure (the experiment repeats Martin & Moyce 1952, Phil. Trans. R. Soc. A 244).
KOSHIZUKA_OKA_T = np.array([0.0, 0.381, 0.769, 1.153, 1.537, 1.935, 2.323, 2.719, 3.096])
KOSHIZUKA_OKA_Z = np.array([1.000, 1.111, 1.252, 1.505, 1.892, 2.241, 2.615, 3.003, 3.624])


@dataclass
class Measurement:
    """The error of one run against its case's reference."""

    case: str
    error: float
    tolerance: float
    passed: bool
    metric: str
    particles: int
    spacing: float
    wall_time: float
    status: str
    details: dict = field(default_factory=dict)
    run_dir: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Case:
    name: str
    metric: str
    tolerance: float
    tolerance_source: str
    error: Callable[[Trajectory, C.SceneConfig], tuple[float, dict]]
    figure: Callable[[Trajectory, C.SceneConfig, Path], Path]
    spacings: tuple[float, ...] = ()   # convergence ladder, coarse to fine
    reference: str = ""

    @property
    def config(self) -> Path:
        return CONFIG_DIR / f"{self.name}.yaml"


# ------------------------------------------------------------------------ Sod
SOD_WINDOW = (-0.4, 0.4)


def _sod_states(cfg: C.SceneConfig):
    from .riemann import State

    blocks = cfg.particles.blocks
    gamma = cfg.material.eos.gamma
    left = State(blocks[0].density, (blocks[0].velocity or [0.0])[0], blocks[0].pressure)
    right = State(blocks[1].density, (blocks[1].velocity or [0.0])[0], blocks[1].pressure)
    return left, right, gamma, float(blocks[0].hi[0])


def sod_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """L1 errors of density, velocity and pressure at the last frame against the
    exact solution, as length-weighted means over x in SOD_WINDOW (the plane
    walls at the tube's ends cut the kernel; the waves stay inside the window)."""
    from .riemann import sample, star_state

    left, right, gamma, x0 = _sod_states(cfg)
    x = tr.position[-1][:, 0]
    t = float(tr.time[-1])
    rho = tr.density[-1]
    u = tr.velocity[-1][:, 0]
    p = tr.pressure[-1]
    sel = (x >= SOD_WINDOW[0]) & (x <= SOD_WINDOW[1])
    re, ue, pe = sample(left, right, gamma, x, t, x0)
    vol = tr.mass / rho                      # each particle's share of the length
    w = vol[sel] / vol[sel].sum()
    star = star_state(left, right, gamma)
    contact = x0 + star.u * t
    plateau = sel & (np.abs(x - (contact - 0.05)) < 0.02)  # between the fan's tail and the contact
    near = sel & (np.abs(x - contact) < 0.05)
    d = {
        "L1_density": float(np.sum(w * np.abs(rho - re)[sel])),
        "L1_velocity": float(np.sum(w * np.abs(u - ue)[sel])),
        "L1_pressure": float(np.sum(w * np.abs(p - pe)[sel])),
        "p_star": float(np.median(p[plateau])) if plateau.any() else float("nan"),
        "u_star": float(np.median(u[plateau])) if plateau.any() else float("nan"),
        "p_star_exact": star.p,
        "u_star_exact": star.u,
        # the pressure blip at the contact: max |p - p*| / p* within 0.05 of it
        "contact_blip": float(np.max(np.abs(p[near] - star.p)) / star.p) if near.any() else float("nan"),
        "time": t,
    }
    if "internal_energy" in tr.fields:  # over every frame
        d["min_internal_energy"] = float(np.min(tr.fields["internal_energy"]))
    return d["L1_density"], d


#: the contact blip the equal-mass Sod case allows (PySPH 1.0b2 on the same set-up:
#: GSPH 0.3 %, ADKE 0.8 %, MPM 6.6 %, MAGMA2 12 %)
SOD_BLIP = 0.01


def sod_equal_mass_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """:func:`sod_error` with the contact blip as a second target (at most SOD_BLIP)."""
    err, d = sod_error(tr, cfg)
    d["fails"] = [f"contact blip {d['contact_blip']:.2%} > {SOD_BLIP:.0%}"] if not d["contact_blip"] <= SOD_BLIP else []
    return err, d


def blast_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """Toro's test 3 (a strong blast, p 1000 | 0.01): the L1 density error over
    SOD_WINDOW as for Sod, the shell's density (median over the middle half of the
    shell between contact and shock) against the exact rho*_R, the shock's position
    (the last particle whose density is above the mean of shell and pre-shock density), and
    every particle's thermal energy positive (else the case fails)."""
    from .riemann import shock_speed, star_state

    err, d = sod_error(tr, cfg)
    left, right, gamma, x0 = _sod_states(cfg)
    star = star_state(left, right, gamma)
    t = d["time"]
    x = tr.position[-1][:, 0]
    rho = tr.density[-1]
    contact = x0 + star.u * t
    shock = x0 + shock_speed(right, star.p, gamma, 1.0) * t
    shell = (x > contact + 0.25 * (shock - contact)) & (x < contact + 0.75 * (shock - contact))
    mid = 0.5 * (star.rho_right + right.rho)
    order = np.argsort(x)
    xs, rs = x[order], rho[order]
    behind = np.nonzero((xs > contact) & (rs >= mid))[0]  # the shell; the shock is its right end
    d.update({
        "shell_density": float(np.median(rho[shell])) if shell.any() else float("nan"),
        "shell_density_exact": star.rho_right,
        "shock_position": float(xs[behind[-1]]) if behind.size else float("nan"),
        "shock_position_exact": shock,
    })
    emin = d.get("min_internal_energy", float("nan"))
    d["fails"] = [] if emin > 0 else [f"thermal energy {emin:.3g} <= 0"]
    return err, d


# ----------------------------------------------------------------- wall shock
#: x in [WALL_WINDOW, wall] is measured (the gas's far end stays outside it)
WALL_WINDOW = 0.2
#: PySPH 1.0b2's best scheme on the same work (its wallshock example, 500 particles over
#: 0.2 m, t = 0.4, measured with benchmarks/pysph_wall_shock.py): ADKE, L1 0.0071 with the
#: wall particle's density 0.29 % low (GSPH 0.0101 and 0.004 %, MPM 0.0099 and 14 %)
WALL_TOLERANCE = 0.0071
WALL_DIP = 0.003
WALL_TOLERANCE_SOURCE = ("PySPH 1.0b2's best scheme on the same work, ADKE (its wallshock example at 500 "
                         "particles per 0.2 m: 0.0071); also the wall particle's density within 0.3 % of rho* "
                         "(ADKE 0.29 %; GSPH 0.004 %, MPM 14 %)")


def _wall_shock_setup(cfg: C.SceneConfig):
    """The inflow state, gamma and the wall's position; the exact solution is that
    of two equal streams colliding at the wall (the symmetric Riemann problem)."""
    from .riemann import State

    b = cfg.particles.blocks[0]
    inflow = State(b.density, (b.velocity or [0.0])[0], b.pressure)
    return inflow, State(inflow.rho, -inflow.u, inflow.p), cfg.material.eos.gamma, float(cfg.boundaries[0].point[0])


def wall_shock_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """A cold gas streaming into a wall (the wall-shock problem, Noh 1987; PySPH's
    ``wallshock`` example as two colliding streams): at the last frame, the L1
    density error over the WALL_WINDOW next to the wall (length-weighted, as for
    Sod), the density and thermal energy of the particle nearest the wall against
    the post-shock state (the "wall heating" of Noh 1987 is a density dip and an
    energy excess there; the dip is a second target, WALL_DIP), and the shock's
    position (where the density crosses the mean of the two states).  Fails where
    a particle is behind the wall."""
    from .riemann import sample, shock_speed, star_state

    inflow, mirrored, gamma, wall = _wall_shock_setup(cfg)
    t = float(tr.time[-1])
    x = tr.position[-1][:, 0]
    rho = tr.density[-1]
    e = tr.fields["internal_energy"][-1]
    star = star_state(inflow, mirrored, gamma)
    e_star = star.p / ((gamma - 1.0) * star.rho_left)
    sel = x >= wall - WALL_WINDOW
    re, _, _ = sample(inflow, mirrored, gamma, x, t, wall)
    vol = tr.mass / rho
    w = vol[sel] / vol[sel].sum()
    order = np.argsort(x)
    xs, rs = x[order], rho[order]
    mid = 0.5 * (star.rho_left + inflow.rho)
    shocked = np.nonzero(rs >= mid)[0]
    k = int(np.argmax(x))  # the particle nearest the wall
    d = {
        "L1_density": float(np.sum(w * np.abs(rho - re)[sel])),
        "wall_density": float(rho[k]),
        "wall_energy": float(e[k]),
        "post_shock_density": star.rho_left,
        "post_shock_energy": e_star,
        "wall_density_dip": float(1.0 - rho[k] / star.rho_left),
        "wall_energy_excess": float(e[k] / e_star - 1.0),
        "shock_position": float(xs[shocked[0]]) if shocked.size else float("nan"),
        "shock_position_exact": wall + shock_speed(inflow, star.p, gamma, -1.0) * t,
        "time": t,
        "min_internal_energy": float(np.min(tr.fields["internal_energy"])),
    }
    d["fails"] = [f"a particle is behind the wall (x = {x.max():.6g} > {wall:g})"] if x.max() > wall else []
    if not abs(d["wall_density_dip"]) <= WALL_DIP:
        d["fails"].append(f"density at the wall {d['wall_density_dip']:.2%} off rho* (> {WALL_DIP:.1%})")
    return d["L1_density"], d


def wall_shock_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    from .riemann import sample

    plt = pyplot()
    inflow, mirrored, gamma, wall = _wall_shock_setup(cfg)
    t = float(tr.time[-1])
    xs = np.linspace(wall - 1.5 * WALL_WINDOW, wall, 1201)
    re, _, pe = sample(inflow, mirrored, gamma, xs, t, wall)
    x = tr.position[-1][:, 0]
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for ax, field, exact, label in ((axs[0], tr.density[-1], re, "density [kg/m]"),
                                    (axs[1], tr.fields["internal_energy"][-1],
                                     pe / ((gamma - 1.0) * re), "thermal energy [J/kg]")):
        ax.plot(xs, exact, "k-", lw=1, label="exact")
        ax.plot(x, field, ".", ms=2.5, color="tab:red", label=f"sphrun, {tr.n} particles")
        ax.set_xlim(xs[0], wall)
        ax.set_xlabel("x [m]")
        ax.set_ylabel(label)
    axs[0].legend(fontsize=8)
    axs[0].set_title(f"wall shock at t = {t:g} s (wall at x = {wall:g})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def sod_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    from .riemann import sample

    plt = pyplot()
    left, right, gamma, x0 = _sod_states(cfg)
    t = float(tr.time[-1])
    x = tr.position[-1][:, 0]
    xs = np.linspace(-0.5, 0.5, 2001)
    ex = sample(left, right, gamma, xs, t, x0)
    sim = (tr.density[-1], tr.velocity[-1][:, 0], tr.pressure[-1])
    fig, axs = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, name, s, e in zip(axs, ("density", "velocity", "pressure"), sim, ex):
        ax.plot(xs, e, "k-", lw=1, label="exact (Toro ch. 4)")
        ax.plot(x, s, ".", ms=2.5, color="tab:red", label=f"sphrun, {tr.n} particles")
        ax.set_xlabel("x")
        ax.set_title(name)
        ax.axvspan(-0.5, SOD_WINDOW[0], color="0.92")
        ax.axvspan(SOD_WINDOW[1], 0.5, color="0.92")
    axs[0].legend(fontsize=8)
    fig.suptitle(f"Sod shock tube at t = {t:.3g} (grey: outside the error window)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --------------------------------------------------------------------- Sedov
#: xi0 of the Sedov-Taylor similarity solution R = xi0 (E t^2 / rho)^(1/(D+2)) as
#: Kamm & Timmes 2007 (LA-UR-07-2849) tabulate it, by (dimension, gamma): the
#: values sphrun.sedov's energy integral is tested against
SEDOV_XI0 = {(2, 1.4): 1.00402, (3, 5.0 / 3.0): 1.15167}


def sedov_profile(tr: Trajectory, frame: int = -1, width: Optional[float] = None):
    """The azimuthally averaged density of a point blast centred at the origin:
    (bin centres r, mean density per bin), bins of ``width`` (default the spacing)."""
    x = tr.position[frame]
    r = np.sqrt(np.sum(x * x, axis=1))
    cfg = tr.scene()
    w = width or cfg.particles.spacing
    edges = np.arange(0.0, r.max() + w, w)
    k = np.digitize(r, edges) - 1
    cnt = np.bincount(k, minlength=len(edges))
    tot = np.bincount(k, weights=tr.density[frame], minlength=len(edges))
    keep = cnt > 0
    return (edges[:-1] + 0.5 * w)[keep[:-1]], (tot[:-1] / np.maximum(cnt[:-1], 1))[keep[:-1]]


def _parabola_peak(r, y, k):
    """Where the parabola through the bins k-1, k, k+1 of a profile peaks (the bin
    centre r[k] at the ends or where the three do not bend down): the peak to a
    fraction of the bin width, which at 30 bins a radius would be a 3 % step."""
    if k == 0 or k == len(r) - 1:
        return float(r[k])
    curv = y[k - 1] - 2.0 * y[k] + y[k + 1]
    if not curv < 0.0:
        return float(r[k])
    w = 0.5 * (r[k + 1] - r[k - 1])
    return float(r[k] + w * 0.5 * (y[k - 1] - y[k + 1]) / curv)


#: the Sedov cases' bound on the total energy's drift (issue target for gas runs without walls)
SEDOV_DRIFT = 1e-4


def _total_energy(tr: Trajectory) -> np.ndarray:
    """The total energy, thermal plus kinetic, at each saved observables row."""
    obs = tr.observables
    return obs["thermal_energy"] + obs["kinetic_energy"]


def _energy_drift(tr: Trajectory) -> float:
    """(E_end - E_start) / E_start of the total energy (:func:`_total_energy`)."""
    etot = _total_energy(tr)
    return float((etot[-1] - etot[0]) / etot[0])


def _sedov_measure(tr: Trajectory, cfg: C.SceneConfig):
    """What the Sedov case and its figure both read of a run: (similarity solution,
    initial total energy, ambient density, time, bin centres, the azimuthally
    averaged density, the exact density averaged in the same bins)."""
    from .sedov import SedovSolution

    sol = SedovSolution(cfg.dimension, cfg.material.eos.gamma)
    rho0 = cfg.particles.blocks[0].density or cfg.material.rho0
    energy = float(_total_energy(tr)[0])
    t = float(tr.time[-1])
    r, rho = sedov_profile(tr)
    w = cfg.particles.spacing
    exact = sol.binned_density(r - 0.5 * w, r + 0.5 * w, energy, t, rho0)
    return sol, energy, rho0, t, r, rho, exact


def sedov_error(tr: Trajectory, cfg: C.SceneConfig, measured=None) -> tuple[float, dict]:
    """Relative error of the shock radius (where the azimuthally averaged density
    peaks, between bins by a parabola through the highest three) against
    R = xi0 (E t^2 / rho)^(1/(D+2)) (sphrun.sedov), with E the run's initial total
    energy; the peak density against (gamma + 1)/(gamma - 1) rho, at least 80 %
    of it (else the case fails); every particle's thermal energy positive; the
    total energy kept to 1e-4 of itself (the box is periodic, so nothing takes
    energy by design; the gas issue's target for runs without walls).

    Beside them, what the same bins make of the exact solution: its density
    averaged in each bin as equal-mass particles average it (``binned_exact_peak``,
    the most a scheme could show in these bins: behind the shock the exact
    density falls from 6 to 4.6 within 2 % of R in 2D), the peak as a fraction of
    it, the radius the same parabola reads on it (``shock_radius_binned_exact``:
    the measurement's own bias, -1.6 % in 2D at 100 x 100, -0.9 % in 3D at 30^3),
    and the L1 error of the averaged profile against the binned exact one over
    r < 1.2 R (``L1_profile``, volume-weighted).  ``measured``: what
    _sedov_measure read of the run, where the caller has it."""
    sol, energy, rho0, t, r, rho, exact = measured or _sedov_measure(tr, cfg)
    d, gamma = cfg.dimension, sol.gamma
    radius = sol.shock_radius(energy, t, rho0)
    k = int(np.argmax(rho))
    peak_exact = (gamma + 1.0) / (gamma - 1.0) * rho0
    r_peak = _parabola_peak(r, rho, k)
    err = abs(r_peak - radius) / radius
    within = r < 1.2 * radius
    vol = r[within] ** (d - 1)
    l1 = float(np.sum(np.abs(rho[within] - exact[within]) * vol) / np.sum(vol))
    emin = float(np.min(tr.fields["internal_energy"]))
    drift = _energy_drift(tr)
    details = {"shock_radius": float(r_peak), "shock_radius_exact": radius, "peak_density": float(rho[k]),
               "peak_density_exact": peak_exact, "peak_fraction": float(rho[k] / peak_exact),
               "binned_exact_peak": float(exact.max()),
               "shock_radius_binned_exact": _parabola_peak(r, exact, int(np.argmax(exact))),
               "binned_exact_fraction": float(exact.max() / peak_exact),
               "peak_of_binned_exact": float(rho[k] / exact.max()), "L1_profile": l1,
               "energy": energy, "energy_drift": drift, "min_internal_energy": emin, "time": t}
    fails = []
    if not rho[k] >= 0.8 * peak_exact:
        fails.append(f"peak density {rho[k] / peak_exact:.0%} of exact < 80 % (the exact solution "
                     f"averaged in the same bins: {exact.max() / peak_exact:.0%})")
    if not emin > 0:
        fails.append(f"thermal energy {emin:.3g} <= 0")
    if not abs(drift) <= SEDOV_DRIFT:
        fails.append(f"energy drift {drift:.2g} of the total, beyond {SEDOV_DRIFT:g} (time.cfl sets it: "
                     "the pair terms conserve energy, the time step does not)")
    details["fails"] = fails
    return err, details


def sedov_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    measured = _sedov_measure(tr, cfg)
    _, det = sedov_error(tr, cfg, measured)
    sol, energy, rho0, t, r, rho, exact = measured
    x = tr.position[-1]
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    axs[0].plot(np.sqrt(np.sum(x * x, axis=1)), tr.density[-1], ".", ms=1, color="0.7", label="particles")
    axs[0].plot(r, rho, "-", color="tab:red", label="azimuthal mean")
    rr = np.linspace(0.0, float(r.max()), 2000)
    axs[0].plot(rr, sol.profile(rr, energy, t, rho0)[0], "-", color="k", lw=1, label="exact (Sedov)")
    axs[0].plot(r, exact, "--", color="tab:blue", lw=1, label="exact, averaged in the same bins")
    axs[0].axvline(det["shock_radius_exact"], color="k", lw=1, ls="--", label="exact shock radius")
    axs[0].axhline(det["peak_density_exact"], color="k", lw=1, ls=":", label="(gamma+1)/(gamma-1) rho")
    axs[0].set_xlabel("r")
    axs[0].set_ylabel("density")
    axs[0].legend(fontsize=8)
    sc = axs[1].scatter(x[:, 0], x[:, 1], c=tr.density[-1], s=1, cmap="viridis")
    axs[1].set_aspect("equal")
    fig.colorbar(sc, ax=axs[1], label="density")
    fig.suptitle(f"Sedov-Taylor blast at t = {det['time']:.3g}: R = {det['shock_radius']:.4f} "
                 f"(exact {det['shock_radius_exact']:.4f}), peak {det['peak_fraction']:.0%} of exact "
                 f"(the exact solution in these bins: {det['binned_exact_fraction']:.0%})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------- Gresho
def gresho_velocity(r):
    """Azimuthal velocity of the Gresho-Chan vortex (Gresho & Chan 1990; Liska &
    Wendroff 2003): 5r for r < 0.2, 2 - 5r for 0.2 <= r < 0.4, 0 beyond."""
    r = np.asarray(r, dtype=float)
    return np.where(r < 0.2, 5.0 * r, np.where(r < 0.4, 2.0 - 5.0 * r, 0.0))


def _gresho_vphi(tr: Trajectory, frame: int = -1):
    x, v = tr.position[frame], tr.velocity[frame]
    r = np.hypot(x[:, 0], x[:, 1])
    vphi = np.where(r > 0.0, (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) / np.where(r > 0.0, r, 1.0), 0.0)
    return r, vphi


#: the Gresho case's tolerance at 50 x 50 particles and where it comes from
GRESHO_TOLERANCE = 0.0574
GRESHO_SOURCE = ("PySPH 1.0b2's best scheme on the same 50 x 50 lattice and metric (benchmarks/pysph_gresho.py): "
                 "ADKE 0.0574; PSPH 0.0662, TSPH 0.0680, GSPH 0.138, MPM 0.166, MAGMA2 stopped in its first steps")
#: the Gresho case's radial bins for the profile: 25 rings over r < 0.5
GRESHO_BINS = np.linspace(0.0, 0.5, 26)


def _gresho_rings(r, vphi):
    """(mean r, mean v_phi) of the particles in each ring of GRESHO_BINS."""
    ring = np.digitize(r, GRESHO_BINS) - 1
    rings = range(len(GRESHO_BINS) - 1)
    return (np.array([r[ring == b].mean() for b in rings]), np.array([vphi[ring == b].mean() for b in rings]))


def gresho_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """Mean |v_phi - v_exact(r)| over the particles with r < 0.5 at the last frame
    (the vortex is steady: the exact solution is the start); also the same over
    25 rings (the profile without the particle noise), the ring of the highest
    mean v_phi (exact 1 at r = 0.2), the run's relative energy drift and the
    largest per-particle alpha of a viscosity switch after t = 0.1."""
    r, vphi = _gresho_vphi(tr)
    sel = r < 0.5
    err = float(np.mean(np.abs(vphi - gresho_velocity(r))[sel]))
    rb, vb = _gresho_rings(r[sel], vphi[sel])
    d = {"L1_rings": float(np.mean(np.abs(vb - gresho_velocity(rb)))), "peak_velocity": float(vb.max()),
         "peak_radius": float(rb[int(np.argmax(vb))]), "energy_drift": _energy_drift(tr),
         "time": float(tr.time[-1])}
    if "viscosity_alpha" in tr.fields:
        late = np.asarray(tr.time) > 0.1
        if late.any():
            d["alpha_max_after_0.1"] = float(np.max(tr.fields["viscosity_alpha"][late]))
    if "internal_energy" in tr.fields:
        d["min_internal_energy"] = float(np.min(tr.fields["internal_energy"]))
    return err, d


def gresho_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    err, det = gresho_error(tr, cfg)
    r, vphi = _gresho_vphi(tr)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    axs[0].plot(r, vphi, ".", ms=1.5, color="0.6", label=f"particles, t = {det['time']:.3g}")
    rr = np.linspace(0.0, 0.5, 501)
    axs[0].plot(rr, gresho_velocity(rr), "-", color="k", lw=1, label="exact (steady)")
    axs[0].plot(*_gresho_rings(r, vphi), "o-", ms=3, color="tab:red", label="ring means")
    axs[0].set_xlim(0.0, 0.5)
    axs[0].set_xlabel("r")
    axs[0].set_ylabel("azimuthal velocity")
    axs[0].legend(fontsize=8)
    x = tr.position[-1]
    sc = axs[1].scatter(x[:, 0], x[:, 1], c=vphi, s=2, cmap="viridis", vmin=0.0, vmax=1.0)
    axs[1].set_aspect("equal")
    fig.colorbar(sc, ax=axs[1], label="azimuthal velocity")
    fig.suptitle(f"Gresho-Chan vortex at t = {det['time']:.3g}: mean |v_phi - v_exact| = {err:.4f}, "
                 f"peak {det['peak_velocity']:.3f} (exact 1)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------- Kelvin-Helmholtz
KH_DIR = Path(__file__).resolve().parent / "reference" / "kelvin_helmholtz_mcnally2012"
#: the reference column of the grid code's curves (the finest grid) and the window of the metric
KH_REFERENCE, KH_WINDOW = "nx256", (0.0, 2.0)
#: the case's tolerance at 64 x 64 particles and where it comes from
KH_TOLERANCE = 0.190
KH_TOLERANCE_SOURCE = ("PySPH 1.0b2's best scheme on the same 64 x 64 lattice and metric "
                       "(benchmarks/pysph_kelvin_helmholtz.py): PSPH 0.190; TSPH 0.209, ADKE 0.447, CRKSPH 0.586, "
                       "GSPH 0.637, MPM 0.693 (the grid code itself on 64^2 cells: 0.058)")


def kh_mode_amplitude(x, y, vy, vol) -> float:
    """The amplitude of the seeded mode (McNally, Lyra & Passy 2012, eq. 10-13)
    in a unit box: with d(y) = exp(-4 pi |y - 1/4|) below y = 1/2 and
    exp(-4 pi |(1 - y) - 1/4|) above it,

        s = sum_i v_y,i V_i d(y_i) sin(4 pi x_i),   c = (the same with cos),
        M = 2 sqrt((s / sum_i V_i d(y_i))^2 + (c / sum_i V_i d(y_i))^2),

    each element weighted by its volume V_i (m_i / rho_i for a particle, the
    area of a grid cell; McNally et al. weight a particle by h_i^2, the same up
    to a constant where h follows the density).  v_y = A sin(4 pi x) gives M = A."""
    x, y, vy, vol = (np.asarray(a, dtype=float) for a in (x, y, vy, vol))
    yy = np.where(y < 0.5, y, 1.0 - y)
    w = vol * np.exp(-4.0 * np.pi * np.abs(yy - 0.25))
    s = np.sum(vy * w * np.sin(4.0 * np.pi * x))
    c = np.sum(vy * w * np.cos(4.0 * np.pi * x))
    return float(2.0 * math.hypot(s, c) / np.sum(w))


def kh_history(tr: Trajectory, cfg: C.SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """(time, mode amplitude) at each frame, positions taken into the unit box."""
    lo = np.asarray(cfg.domain.lo, float)
    size = np.asarray(cfg.domain.hi, float) - lo
    amp = []
    for k in range(len(tr.time)):
        u = np.mod((tr.position[k] - lo) / size, 1.0)
        amp.append(kh_mode_amplitude(u[:, 0], u[:, 1], tr.velocity[k][:, 1], tr.mass / tr.density[k]))
    return np.asarray(tr.time, float), np.asarray(amp)


@functools.lru_cache(maxsize=1)
def kh_references() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The grid code's mode amplitude over time, one curve per grid (column
    ``nx64`` ... of ``pyro2_fv4_mode_amplitude.csv``)."""
    data = np.genfromtxt(KH_DIR / "pyro2_fv4_mode_amplitude.csv", delimiter=",", names=True)
    return {name: (data["time"], data[name]) for name in data.dtype.names if name != "time"}


def _kh_relative_error(t, amp, ref) -> float:
    sel = (t >= KH_WINDOW[0] - 1e-9) & (t <= KH_WINDOW[1] + 1e-9)
    exact = np.interp(t[sel], *ref)
    return float(np.mean(np.abs(amp[sel] - exact) / exact))


def kelvin_helmholtz_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """Mean relative error of the mode amplitude against the grid code's finest
    run, over the frames with t in KH_WINDOW; also the amplitude at t = 1, 1.5
    and 2 beside the reference's, the same error of the grid code's runs on
    coarser grids (the accuracy of a fourth-order grid code on as many
    elements), the relative energy drift and the least thermal energy."""
    t, amp = kh_history(tr, cfg)
    refs = kh_references()
    ref = refs[KH_REFERENCE]
    err = _kh_relative_error(t, amp, ref)
    d = {"time": float(t[-1]),
         "amplitude": {f"{x:g}": {"sim": float(np.interp(x, t, amp)), "reference": float(np.interp(x, *ref))}
                       for x in (1.0, 1.5, 2.0) if x <= t[-1] + 1e-9},
         "grid_code_error": {name: _kh_relative_error(*curve, ref) for name, curve in refs.items()
                             if name != KH_REFERENCE},
         "energy_drift": _energy_drift(tr)}
    if "internal_energy" in tr.fields:
        d["min_internal_energy"] = float(np.min(tr.fields["internal_energy"]))
    if t[-1] < KH_WINDOW[1] - 1e-9:
        d["fails"] = [f"the run ends at t = {t[-1]:.3g}, before the window's end {KH_WINDOW[1]:g}"]
    return err, d


def kelvin_helmholtz_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    t, amp = kh_history(tr, cfg)  # every frame read once; the error from it as kelvin_helmholtz_error's
    err = _kh_relative_error(t, amp, kh_references()[KH_REFERENCE])
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.4))
    for (name, (rt, ra)), shade in zip(sorted(kh_references().items(), key=lambda kv: int(kv[0][2:])),
                                       ("0.75", "0.5", "0.0")):
        axs[0].plot(rt, ra, "-", color=shade, lw=1, label=f"grid code (pyro2 fv4), {name[2:]}$^2$ cells")
    axs[0].plot(t, amp, "o-", ms=3, color="tab:red", label=f"sphrun, {tr.n} particles (error {err:.3f})")
    axs[0].set_yscale("log")
    axs[0].set_xlabel("t")
    axs[0].set_ylabel("mode amplitude (McNally et al. 2012)")
    axs[0].legend(fontsize=8)
    lo = np.asarray(cfg.domain.lo, float)
    size = np.asarray(cfg.domain.hi, float) - lo
    u = np.mod((tr.position[-1] - lo) / size, 1.0) * size + lo
    sc = axs[1].scatter(u[:, 0], u[:, 1], c=tr.density[-1], s=2.0, cmap="viridis")
    axs[1].set_aspect("equal")
    axs[1].set_title(f"density at t = {t[-1]:.3g}")
    fig.colorbar(sc, ax=axs[1])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --------------------------------------------------------------- Taylor-Green
def _tg_rate(cfg: C.SceneConfig) -> float:
    nu = cfg.physics.viscosity.nu if cfg.physics.viscosity is not None else 0.0
    length = cfg.domain.hi[0] - cfg.domain.lo[0]
    return -8.0 * math.pi**2 * nu / length**2


def _tg_amplitude(tr: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Velocity amplitude from the kinetic energy: for the vortex E_k = M U^2 / 4."""
    t = tr.observables["time"]
    return t, np.sqrt(4.0 * tr.observables["kinetic_energy"] / tr.mass.sum())


def taylor_green_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """Relative error of the decay rate b fitted (least squares) to ln U(t) over
    the whole run, U from the kinetic energy; also the amplitude at the end."""
    b = _tg_rate(cfg)
    t, amp = _tg_amplitude(tr)
    fit = float(np.polyfit(t, np.log(amp), 1)[0])
    x = tr.position[-1]
    v = tr.velocity[-1]
    length = cfg.domain.hi[0] - cfg.domain.lo[0]
    k = 2.0 * math.pi / length
    u0 = float(amp[0])
    T = float(tr.time[-1])
    ue = -u0 * math.exp(b * T) * np.cos(k * x[:, 0]) * np.sin(k * x[:, 1])
    ve = u0 * math.exp(b * T) * np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])
    l1 = float(np.mean(np.hypot(v[:, 0] - ue, v[:, 1] - ve)) / (u0 * math.exp(b * T)))
    d = {"decay_rate": fit, "decay_rate_exact": b, "amplitude_ratio_end": float(amp[-1] / (u0 * math.exp(b * t[-1]))),
         "L1_velocity_relative": l1, "time": T}
    return abs(fit - b) / abs(b), d


def taylor_green_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    b = _tg_rate(cfg)
    t, amp = _tg_amplitude(tr)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    axs[0].semilogy(t, amp / amp[0], color="tab:red", label=f"sphrun, {tr.n} particles")
    axs[0].semilogy(t, np.exp(b * t), "k--", label=f"exact exp({b:.3f} t)")
    axs[0].set_xlabel("t [s]")
    axs[0].set_ylabel("velocity amplitude / U")
    axs[0].legend()
    x = tr.position[-1]
    sp = np.hypot(*tr.velocity[-1].T)
    sc = axs[1].scatter(x[:, 0], x[:, 1], c=sp, s=3, cmap="viridis")
    axs[1].set_aspect("equal")
    axs[1].set_title(f"speed at t = {tr.time[-1]:.3g}")
    fig.colorbar(sc, ax=axs[1])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------ hydrostatic tank
def _tank_geometry(cfg: C.SceneConfig):
    b = cfg.particles.blocks[0]
    return float(b.lo[0]), float(b.hi[0]), float(b.lo[1]), float(b.hi[1])


def _tank_exact(cfg: C.SceneConfig, y: np.ndarray) -> np.ndarray:
    """The exact profile at heights y: the one the fluid block started from."""
    from .scenes import hydrostatic_pressure

    y = np.asarray(y, dtype=float)
    return hydrostatic_pressure(cfg, cfg.particles.blocks[0], np.stack([np.zeros_like(y), y], axis=1))


def tank_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """Relative L2 pressure error sqrt(sum (p - p_exact)^2 / sum p_exact^2) at the
    last frame, over particles more than one spacing from the side walls and
    the floor (the first layer, whose kernel the walls cut)."""
    x0, x1, y0, _ = _tank_geometry(cfg)
    dx = cfg.particles.spacing
    nf = tr.fluid
    x = tr.position[-1][:nf]
    p = tr.pressure[-1][:nf]
    sel = (x[:, 0] > x0 + dx) & (x[:, 0] < x1 - dx) & (x[:, 1] > y0 + dx)
    pe = _tank_exact(cfg, x[:, 1])
    err = float(np.sqrt(np.sum((p - pe)[sel] ** 2) / np.sum(pe[sel] ** 2)))
    g = abs(cfg.physics.gravity[1])
    _, _, _, top = _tank_geometry(cfg)
    linear = cfg.material.rho0 * g * np.maximum(top - x[:, 1], 0.0)
    err_lin = float(np.sqrt(np.sum((p - linear)[sel] ** 2) / np.sum(linear[sel] ** 2)))
    all_err = float(np.sqrt(np.sum((p - pe) ** 2) / np.sum(pe**2)))
    return err, {"L2_vs_linear": err_lin, "L2_all_particles": all_err, "particles_used": int(sel.sum()),
                 "max_speed_end": float(np.max(np.hypot(*tr.velocity[-1].T))), "time": float(tr.time[-1])}


def tank_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    _, _, y0, top = _tank_geometry(cfg)
    nf = tr.fluid
    x = tr.position[-1][:nf]
    ys = np.linspace(y0, top, 200)
    g = abs(cfg.physics.gravity[1])
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(tr.pressure[-1][:nf], top - x[:, 1], ".", ms=2, color="tab:red", label=f"sphrun, {nf} fluid particles")
    ax.plot(_tank_exact(cfg, ys), top - ys, "k-", label="exact Tait profile")
    ax.plot(cfg.material.rho0 * g * (top - ys), top - ys, "k:", label="linear rho0 g d")
    ax.invert_yaxis()
    ax.set_xlabel("pressure [Pa]")
    ax.set_ylabel("depth [m]")
    ax.set_title(f"hydrostatic tank at t = {tr.time[-1]:.3g} s")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------ dam break
DAM_T_MAX = 2.7


def _dam_scale(cfg: C.SceneConfig) -> tuple[float, float]:
    b = cfg.particles.blocks[0]
    length = float(b.hi[0] - b.lo[0])
    return length, math.sqrt(2.0 * abs(cfg.physics.gravity[1]) / length)


def dam_front(tr: Trajectory, cfg: C.SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """(T, Z/L) per frame: Z is the largest x of any particle plus half a spacing
    (a particle's extent), measured from the column's left wall."""
    length, s = _dam_scale(cfg)
    x0 = float(cfg.particles.blocks[0].lo[0])
    dx = cfg.particles.spacing
    z = (tr.position[:, :tr.fluid, 0].max(axis=1) + 0.5 * dx - x0) / length
    return tr.time * s, z


def dam_break_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """Mean |Z - Z_exp| / L over Koshizuka & Oka's points with T <= 2.7 (the
    front is interpolated between frames); also the RMS and the largest lead."""
    T, z = dam_front(tr, cfg)
    sel = KOSHIZUKA_OKA_T <= DAM_T_MAX
    if T[-1] < KOSHIZUKA_OKA_T[sel][-1]:
        return float("nan"), {"reason": f"the run ends at T = {T[-1]:.3g}, before T = {DAM_T_MAX}"}
    zs = np.interp(KOSHIZUKA_OKA_T[sel], T, z)
    diff = zs - KOSHIZUKA_OKA_Z[sel]
    return float(np.mean(np.abs(diff))), {
        "rms": float(np.sqrt(np.mean(diff**2))), "max_lead": float(diff.max()), "T_end": float(T[-1]),
        "front_at_T": {f"{t:.3f}": float(v) for t, v in zip(KOSHIZUKA_OKA_T[sel], zs)},
    }


def dam_break_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    T, z = dam_front(tr, cfg)
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2))
    axs[0].plot(T, z, color="tab:red", label=f"sphrun, {tr.n} particles")
    axs[0].plot(KOSHIZUKA_OKA_T, KOSHIZUKA_OKA_Z, "ko", label="Koshizuka & Oka 1996 (experiment)")
    axs[0].axvline(DAM_T_MAX, color="0.7", ls=":")
    axs[0].set_xlim(0, 4)
    axs[0].set_ylim(0.8, 4.2)
    axs[0].set_xlabel("T = t sqrt(2g/L)")
    axs[0].set_ylabel("Z / L")
    axs[0].legend()
    k = int(np.argmin(np.abs(T - 6.0)))
    x = tr.position[k]
    axs[1].scatter(x[:, 0], x[:, 1], s=1, c=np.hypot(*tr.velocity[k].T), cmap="viridis")
    axs[1].set_aspect("equal")
    axs[1].set_title(f"T = {T[k]:.2f}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------- dam break, wall pressure
# Marrone et al. (2011) set-up, Buchner's (2002) sensor P1; the curves and their
# provenance are in sphrun/reference/dam_break_marrone2011 (README.md).
MARRONE_DIR = Path(__file__).resolve().parent / "reference" / "dam_break_marrone2011"
P1_WINDOW = (2.0, 6.45)        # t sqrt(g/H): the mean-absolute-error window
P1_FIRST = (2.0, 4.0)          # where the first impact peak is looked for
P1_SECOND = (5.4, 6.8)         # where the second impact is looked for (experiment 5.8, delta-SPH 6.4)
P1_SMOOTH = 0.05               # the peaks: moving average over the experiment's point spacing
P1_NOISE = 0.1                 # the noise: RMS of the signal minus its moving average over this
P1_RISE = 0.1                  # a second impact rises this far above the plateau (experiment 0.20)
P1_PROBE = "P1"
P1_PEER_TOLERANCE = 0.042      # TrixiParticles' WCSPH H/40 against De Courcy et al. 2024 (mae_peer)


DECOURCY = "incompressible delta-SPH H/400 (De Courcy et al. 2024)"
DECOURCY_BIN = 0.05            # t sqrt(g/H): the digitised points are averaged in bins this wide


def _binned(t: np.ndarray, p: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Points digitised from a figure (unordered, several per abscissa where the curve
    is steep) as one curve: the mean time and mean value of the points in each bin of
    ``width`` that holds any."""
    k = np.floor((t - t.min()) / width).astype(int)
    bins = np.unique(k)
    return (np.array([t[k == b].mean() for b in bins]), np.array([p[k == b].mean() for b in bins]))


@functools.lru_cache(maxsize=1)
def marrone_references() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The reference curves (t sqrt(g/H), p / (rho0 g H)): Buchner's experiment,
    Marrone et al.'s delta-SPH at H/40, H/80 and H/320, TrixiParticles' WCSPH at H/40,
    and De Courcy et al.'s (2024) incompressible delta-SPH at a sensor at the same
    height (their P4), its digitised points averaged in bins of 0.05."""
    exp = np.loadtxt(MARRONE_DIR / "buchner2002_p1_experiment.csv", delimiter=",", skiprows=1)
    mar = np.genfromtxt(MARRONE_DIR / "marrone2011_p1_deltasph.csv", delimiter=",", names=True)
    trixi = json.loads((MARRONE_DIR / "trixiparticles_wcsph_h40_p1.json").read_text())["pressure_P1_fluid_1"]
    H, g, rho0 = 0.6, 9.81, 1000.0
    out = {"experiment (Buchner 2002)": (exp[:, 0], exp[:, 1])}
    for col, label in (("h40", "delta-SPH H/40"), ("h80", "delta-SPH H/80"), ("h320", "delta-SPH H/320")):
        ok = np.isfinite(mar[col])
        out[f"{label} (Marrone et al. 2011)"] = (mar["time"][ok], mar[col][ok])
    out["WCSPH H/40 (TrixiParticles)"] = (np.asarray(trixi["time"]) * math.sqrt(g / H),
                                          np.asarray(trixi["values"]) / (rho0 * g * H))
    dc = np.loadtxt(MARRONE_DIR / "decourcy2024_p4_sim.csv", delimiter=",", skiprows=1)
    out[DECOURCY] = _binned(dc[:, 0], dc[:, 1], DECOURCY_BIN)
    return out


def _moving_average(T: np.ndarray, P: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """P resampled on a uniform grid of T (200 points per unit) and its centred moving
    average over ``width`` (edges: the average over the part of the window inside)."""
    step = 0.005
    grid = np.arange(T[0], T[-1] + 0.5 * step, step)
    u = np.interp(grid, T, P)
    k = max(1, int(round(width / step)))
    ones = np.ones(k)
    avg = np.convolve(u, ones, "same") / np.convolve(np.ones_like(u), ones, "same")
    return grid, avg


def wall_pressure_metrics(T: np.ndarray, P: np.ndarray) -> dict:
    """The figures of a wall-pressure history against the experiment (Buchner 2002):

    - mae: mean |P - P_exp| over the samples with T in [2, 6.45], the experiment
      interpolated linearly to the sample times (on the reference files this gives
      Marrone et al.'s delta-SPH H/40 0.10 and TrixiParticles' WCSPH H/40 0.19, the
      figures of the reference README);
    - mae_peer: the same against De Courcy et al.'s (2024) converged simulation at
      the same height, 0 before its first point (a dry sensor): TrixiParticles'
      WCSPH H/40 0.042, Marrone et al.'s delta-SPH H/40 0.17 and the experiment
      itself 0.23 (the experiment's plateau near 0.6 from T = 2.7 is not what a
      converged simulation gives at this height: it rises from 0.17 at T = 3 to 0.45
      at T = 5);
    - noise: RMS of P minus its moving average over 0.1, over the same window;
    - first peak: height and time of the largest P smoothed over 0.05 in T in [2, 4]
      (and the raw maximum), and the time P (smoothed) first exceeds 0.1;
    - second impact: the largest smoothed P in T in [5.4, 6.8] and its rise above
      the lowest smoothed P between T = 4.6 and it."""
    T = np.asarray(T, float)
    P = np.asarray(P, float)
    ok = np.isfinite(P)
    T, P = T[ok], P[ok]
    eT, eP = marrone_references()["experiment (Buchner 2002)"]
    w = (T >= P1_WINDOW[0]) & (T <= P1_WINDOW[1])
    out: dict = {"samples": int(w.sum())}
    if w.sum() < 10:
        return {**out, "mae": float("nan"), "reason": "fewer than 10 samples in t sqrt(g/H) in [2, 6.45]"}
    out["mae"] = float(np.mean(np.abs(P[w] - np.interp(T[w], eT, eP))))
    dT, dP = marrone_references()[DECOURCY]
    out["mae_peer"] = float(np.mean(np.abs(P[w] - np.interp(T[w], dT, dP, left=0.0))))
    grid, avg = _moving_average(T, P, P1_NOISE)
    wg = (grid >= P1_WINDOW[0]) & (grid <= P1_WINDOW[1])
    out["noise"] = float(np.sqrt(np.mean((np.interp(grid[wg], T, P) - avg[wg]) ** 2)))
    grid, sm = _moving_average(T, P, P1_SMOOTH)
    f = (grid >= P1_FIRST[0]) & (grid <= P1_FIRST[1])
    k = int(np.argmax(np.where(f, sm, -np.inf)))
    out["first_peak"] = float(sm[k])
    out["first_peak_time"] = float(grid[k])
    fr = (T >= P1_FIRST[0]) & (T <= P1_FIRST[1])
    out["first_peak_raw"] = float(P[fr].max()) if fr.any() else float("nan")
    rising = np.nonzero(f & (sm > 0.1))[0]
    out["rise_time"] = float(grid[rising[0]]) if rising.size else float("nan")
    s2 = (grid >= P1_SECOND[0]) & (grid <= P1_SECOND[1])
    if s2.any() and grid[-1] >= P1_SECOND[1] - 0.2:
        k2 = int(np.argmax(np.where(s2, sm, -np.inf)))
        before = (grid >= 4.6) & (grid <= grid[k2])
        out["second_peak"] = float(sm[k2])
        out["second_peak_time"] = float(grid[k2])
        out["second_rise"] = float(sm[k2] - sm[before].min())
    return out


def _p1_history(tr: Trajectory, cfg: C.SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """(t sqrt(g/H), p / (rho0 g H)) at the sensor P1; H is the column's height."""
    b = cfg.particles.blocks[0]
    H = float(b.hi[1] - b.lo[1])
    g = abs(cfg.physics.gravity[1])
    t, p = tr.probes[P1_PROBE]
    p = np.where(np.isfinite(p), p, 0.0)  # a dry sensor (no fluid within its support) reads the gauge 0
    return np.asarray(t) * math.sqrt(g / H), p / (cfg.material.rho0 * g * H)


def dam_pressure_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """Mean |P1 - P1_exp| over t sqrt(g/H) in [2, 6.45] (:func:`wall_pressure_metrics`),
    with the issue's further targets as checks: noise <= 0.05, first peak within 10 %
    of the experiment's height and 0.1 of its time, a second impact (a rise of at
    least 0.1 above the plateau), density within 3 % of rho0; and against the
    converged simulation of De Courcy et al. 2024 at the same height, mae_peer no
    more than TrixiParticles' WCSPH at H/40 (0.042)."""
    if P1_PROBE not in tr.probes:
        return float("nan"), {"reason": f"the run has no probe named {P1_PROBE}"}
    T, P = _p1_history(tr, cfg)
    m = wall_pressure_metrics(T, P)
    wet = np.nonzero(np.isfinite(tr.probes[P1_PROBE][1]))[0]
    m["arrival_time"] = float(T[wet[0]]) if wet.size else float("nan")  # the first fluid at the sensor
    e = wall_pressure_metrics(*marrone_references()["experiment (Buchner 2002)"])
    m["experiment"] = {k: e[k] for k in ("first_peak", "first_peak_time", "rise_time", "second_peak",
                                         "second_peak_time", "second_rise") if k in e}
    rdev = float(tr.summary.get("max_density_deviation", float("nan")))
    m["max_density_deviation"] = rdev
    fails = []
    if not m.get("noise", np.inf) <= 0.05:
        fails.append(f"noise {m.get('noise', float('nan')):.3g} > 0.05")
    if "first_peak" in m:
        if not abs(m["first_peak"] - e["first_peak"]) <= 0.1 * e["first_peak"]:
            fails.append(f"first peak {m['first_peak']:.3g}, not within 10 % of {e['first_peak']:.3g}")
        if not abs(m["first_peak_time"] - e["first_peak_time"]) <= 0.1:
            fails.append(f"first peak at {m['first_peak_time']:.3g}, not within 0.1 of {e['first_peak_time']:.3g}")
    if not m.get("second_rise", -np.inf) >= P1_RISE:
        fails.append(f"no second impact (rise {m.get('second_rise', float('nan')):.3g} < {P1_RISE})")
    if not rdev <= 0.03:
        fails.append(f"density deviates by {rdev:.3g} > 3 % of rho0")
    if not m.get("mae_peer", np.inf) <= P1_PEER_TOLERANCE:
        fails.append(f"mean |P1 - P1_peer| {m.get('mae_peer', float('nan')):.3g} > {P1_PEER_TOLERANCE} "
                     "against De Courcy et al. 2024 (TrixiParticles' WCSPH H/40)")
    fails += [w for w in tr.summary.get("warnings", []) if "inside a wall" in w]
    m["fails"] = fails
    return m["mae"], m


def dam_pressure_peer(run_dir: Path) -> float:
    """mae_peer of the run in ``run_dir`` (:func:`wall_pressure_metrics`): its sensor
    P1 against De Courcy et al.'s (2024) converged simulation, a sweep metric
    (``metric: sphrun.validation:dam_pressure_peer``); NaN for a run that did not
    complete or has no probe P1."""
    tr = load(run_dir)
    if tr.status != "completed" or P1_PROBE not in tr.probes:
        return float("nan")
    return float(wall_pressure_metrics(*_p1_history(tr, tr.scene())).get("mae_peer", float("nan")))


def dam_pressure_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    T, P = _p1_history(tr, cfg)
    fig, axs = plt.subplots(1, 2, figsize=(13, 4.4), gridspec_kw={"width_ratios": [1.6, 1]})
    ax = axs[0]
    refs = marrone_references()
    eT, eP = refs["experiment (Buchner 2002)"]
    ax.plot(eT, eP, "ko", ms=3.5, label="experiment (Buchner 2002)")
    for label, color in (("delta-SPH H/40 (Marrone et al. 2011)", "tab:blue"),
                         ("WCSPH H/40 (TrixiParticles)", "tab:green"), (DECOURCY, "tab:purple")):
        ax.plot(*refs[label], color=color, lw=1.0, label=label)
    ax.plot(T, P, color="tab:red", lw=0.5, alpha=0.5)
    g, sm = _moving_average(T[np.isfinite(P)], P[np.isfinite(P)], P1_SMOOTH)
    ax.plot(g, sm, color="tab:red", lw=1.6, label=f"sphrun H/{round(0.6 / cfg.particles.spacing)}, {tr.n} particles")
    ax.axvspan(*P1_WINDOW, color="0.95", zorder=0)
    ax.set_xlim(1.5, 7.0)
    ax.set_ylim(-0.2, 1.4)
    ax.set_xlabel("t sqrt(g/H)")
    ax.set_ylabel("p / (rho0 g H) at P1")
    ax.legend(fontsize=8)
    s = math.sqrt(abs(cfg.physics.gravity[1]) / (cfg.particles.blocks[0].hi[1] - cfg.particles.blocks[0].lo[1]))
    k = int(np.argmin(np.abs(tr.time * s - 5.8)))
    x = tr.position[k]
    sc = axs[1].scatter(x[:, 0], x[:, 1], s=0.6, c=tr.pressure[k], cmap="viridis", vmin=0,
                        vmax=cfg.material.rho0 * abs(cfg.physics.gravity[1]) * 0.6)
    fig.colorbar(sc, ax=axs[1], label="p [Pa]")
    axs[1].set_aspect("equal")
    axs[1].set_ylim(cfg.domain.lo[1], min(cfg.domain.hi[1], float(x[:tr.fluid, 1].max()) + 0.3))  # the water, not the wall tops
    axs[1].set_title(f"t sqrt(g/H) = {tr.time[k] * s:.2f}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------ ballistic
def _ballistic_params(cfg: C.SceneConfig):
    y0 = float(cfg.particles.blocks[0].positions[0][1])
    plane = cfg.boundaries[0]
    return y0 - float(plane.point[1]), abs(cfg.physics.gravity[1]), plane.response.restitution


def ballistic_exact(t: np.ndarray, h0: float, g: float, e: float) -> np.ndarray:
    """Height above the plane of a particle dropped from rest at h0 at t = 0,
    bouncing with restitution e (the k-th flight starts at speed e^k sqrt(2 g h0))."""
    t = np.asarray(t, dtype=float)
    v = math.sqrt(2.0 * g * h0)
    t1 = v / g
    y = h0 - 0.5 * g * t**2
    start = t1
    speed = e * v
    for _ in range(200):  # flights until they are shorter than anything of interest
        dur = 2.0 * speed / g
        inside = (t >= start) & (t < start + dur)
        tau = t - start
        y = np.where(inside, speed * tau - 0.5 * g * tau**2, y)
        start += dur
        speed *= e
        if dur < 1e-9:
            y = np.where(t >= start, 0.0, y)
            break
    return np.maximum(y, 0.0)


def ballistic_error(tr: Trajectory, cfg: C.SceneConfig) -> tuple[float, dict]:
    """max |y - y_exact| / h0 over all frames, and each rebound's apex against e^(2k) h0."""
    h0, g, e = _ballistic_params(cfg)
    base = float(cfg.boundaries[0].point[1])
    y = tr.position[:, 0, 1] - base
    ye = ballistic_exact(tr.time, h0, g, e)
    err = float(np.max(np.abs(y - ye)) / h0)
    # apexes: the largest height of each flight between impacts
    t1 = math.sqrt(2.0 * h0 / g)
    apex = {}
    start = t1
    for k in range(1, 4):
        dur = 2.0 * e**k * math.sqrt(2.0 * g * h0) / g
        sel = (tr.time > start) & (tr.time < start + dur)
        if sel.any() and start + dur <= tr.time[-1]:
            apex[k] = (float(y[sel].max()), e ** (2 * k) * h0)
        start += dur
    return err, {"apex": {str(k): {"sim": a, "exact": b} for k, (a, b) in apex.items()},
                 "apex_relative_error": max((abs(a - b) / b for a, b in apex.values()), default=float("nan"))}


def ballistic_figure(tr: Trajectory, cfg: C.SceneConfig, path: Path) -> Path:
    plt = pyplot()
    h0, g, e = _ballistic_params(cfg)
    base = float(cfg.boundaries[0].point[1])
    ts = np.linspace(0, float(tr.time[-1]), 2000)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(ts, ballistic_exact(ts, h0, g, e), "k-", lw=1, label=f"exact, e = {e:g}")
    ax.plot(tr.time, tr.position[:, 0, 1] - base, ".", ms=3, color="tab:red", label="sphrun")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("height [m]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------- cases
CASES: dict[str, Case] = {c.name: c for c in (
    Case("sod_equal_mass", "L1 density error, x in [-0.4, 0.4]", 0.0035,
         "the target at 400 equal-mass particles per half metre (PySPH 1.0b2's best scheme on the same work, "
         "MAGMA2: 0.0041); also the contact blip <= 1 % (PySPH's GSPH 0.3 %, ADKE 0.8 %)",
         sod_equal_mass_error, sod_figure, spacings=(0.005, 0.0025, 0.00125, 0.000625),
         reference="exact Riemann solution"),
    Case("blast_tube", "L1 density error, x in [-0.4, 0.4]", 0.012,
         "Toro's test 3 at 400 particles per half metre: PySPH 1.0b2's best scheme on the same work (TSPH "
         "0.0121); every particle's thermal energy positive",
         blast_error, sod_figure, spacings=(0.005, 0.0025, 0.00125), reference="exact Riemann solution"),
    Case("wall_shock", "L1 density error, the 0.2 m next to the wall", WALL_TOLERANCE,
         WALL_TOLERANCE_SOURCE, wall_shock_error, wall_shock_figure, spacings=(0.0016, 0.0008, 0.0004),
         reference="exact solution (symmetric Riemann problem)"),
    Case("sedov_2d", "relative error of the shock radius", 0.02,
         "the target at 100 x 100 particles; also the azimuthally averaged peak density at least 80 % of "
         "(gamma+1)/(gamma-1) (PySPH 1.0b2's MPM on the same work: 62 %) and the total energy kept to 1e-4",
         sedov_error, sedov_figure,
         spacings=(0.02, 0.01, 0.005), reference="Sedov-Taylor similarity solution"),
    Case("gresho", "mean |v_phi - v_exact| over r < 0.5 at t = 1", GRESHO_TOLERANCE,
         GRESHO_SOURCE, gresho_error, gresho_figure, spacings=(0.02, 0.01, 0.005),
         reference="Gresho-Chan vortex (steady)"),
    Case("kelvin_helmholtz", "mean relative error of the mode amplitude, t in [0, 2]", KH_TOLERANCE,
         KH_TOLERANCE_SOURCE, kelvin_helmholtz_error, kelvin_helmholtz_figure,
         spacings=(1.0 / 32.0, 1.0 / 64.0, 1.0 / 128.0),
         reference="grid code (pyro2, fourth-order finite volume, 256^2 cells)"),
    Case("sedov_3d", "relative error of the shock radius", 0.02,
         "as the 2D case, at 30^3 particles; also the spherically averaged peak density at least 80 % of "
         "(gamma+1)/(gamma-1)", sedov_error, sedov_figure,
         spacings=(1.0 / 20.0, 1.0 / 30.0, 1.0 / 40.0), reference="Sedov-Taylor similarity solution"),
    Case("sod", "L1 density error, x in [-0.4, 0.4]", 0.003,
         "target at 400 particles in the left half [-0.5, 0] (dx = 0.00125)",
         sod_error, sod_figure, spacings=(0.005, 0.0025, 0.00125, 0.000625), reference="exact Riemann solution"),
    Case("taylor_green", "relative error of the fitted decay rate", 0.05,
         "at 50^2 particles; the error is first order in dx (0.047 at 25^2), and Mach 0.025 keeps the "
         "weak-compressibility error (~M^2) two orders below it",
         taylor_green_error, taylor_green_figure, spacings=(0.04, 0.02, 0.01),
         reference="exp(-8 pi^2 t / Re)"),
    Case("hydrostatic_tank", "relative L2 pressure error (beyond the first layer)", 0.02,
         "target: 2 % against the exact Tait profile after settling", tank_error, tank_figure,
         reference="exact Tait hydrostatic profile"),
    Case("dam_break", "mean |Z - Z_exp| / L for T <= 2.7", 0.12,
         "target: half of PySPH 1.0b2's example (0.23 L); the experiment's gate opening delays its front",
         dam_break_error, dam_break_figure, reference="Koshizuka & Oka 1996 experiment"),
    Case("dam_break_pressure", "mean |P1 - P1_exp| for t sqrt(g/H) in [2, 6.45]", 0.10,
         "Marrone et al.'s delta-SPH at the same resolution H/40, measured on their published curve "
         "(TrixiParticles' WCSPH at H/40: 0.19); also noise <= 0.05, first peak within 10 % and 0.1, "
         "a second impact, density within 3 %; against De Courcy et al. 2024's converged simulation at the "
         "sensor's height (which the experiment itself misses by 0.23), mean |P1 - P1_peer| at most "
         "TrixiParticles' 0.042", dam_pressure_error, dam_pressure_figure,
         reference="Buchner 2002 experiment; Marrone et al. 2011"),
    Case("ballistic", "max |y - y_exact| / y0", 0.01,
         "leap-frog is exact for constant gravity; what remains is the impact resolved within one step "
         "(g dt^2) and its effect on later flights", ballistic_error, ballistic_figure,
         reference="piecewise parabola with restitution"),
)}


def case(name: str) -> Case:
    try:
        return CASES[name]
    except KeyError:
        raise SphrunError(f"unknown validation case '{name}'; known: {', '.join(CASES)}") from None


# ------------------------------------------------------------------- measuring
def measure(name: str, run_dir: str | Path, wall_time: Optional[float] = None) -> Measurement:
    """The error of the run in ``run_dir`` against case ``name``'s reference."""
    tr = load(run_dir)
    return _measure(case(name), tr, tr.scene(), Path(run_dir), wall_time)


def _measure(c: Case, tr: Trajectory, cfg: C.SceneConfig, run_dir: Path, wall_time: Optional[float]) -> Measurement:
    if tr.status != "completed":
        err, details = float("nan"), {"reason": tr.status_reason}
    else:
        err, details = c.error(tr, cfg)
    if wall_time is None:
        wall_time = float(tr.summary.get("wall_time", float("nan")))
    ok = bool(np.isfinite(err) and err <= c.tolerance and not details.get("fails"))
    return Measurement(case=c.name, error=float(err), tolerance=c.tolerance, passed=ok, metric=c.metric,
                       particles=tr.n, spacing=cfg.particles.spacing, wall_time=wall_time,
                       status=tr.status, details=details, run_dir=str(run_dir))


def _same_config(run_dir: Path, cfg: C.SceneConfig) -> bool:
    """Does ``run_dir`` hold a completed run of exactly this config?"""
    try:
        tr_cfg = (run_dir / "config.yaml").read_text()
        return tr_cfg == C.dump_config(cfg) and read_status(run_dir) == "completed"
    except (OSError, KeyError):
        return False


def run_case(name: str, out: Path, overrides: Optional[dict] = None, rerun: bool = False,
             on_progress=None) -> Measurement:
    """Run case ``name`` (with config overrides) into ``out`` unless a completed run of
    the same config is there, then measure it and draw its figure."""
    from .runner import run

    c = case(name)
    cfg = C.load_config(c.config, overrides or {})
    out = Path(out)
    wall = None
    if rerun or not _same_config(out, cfg):
        t0 = _time.perf_counter()
        run(cfg, out, overwrite=True, source=str(c.config), config_path=c.config, on_progress=on_progress)
        wall = _time.perf_counter() - t0
    tr = load(out)
    scene = tr.scene()
    m = _measure(c, tr, scene, out, wall)
    if m.status == "completed":
        c.figure(tr, scene, out / f"{name}.png")
    (out / "validation.json").write_text(json.dumps(m.to_dict(), indent=1, default=float))
    return m


@dataclass
class Convergence:
    case: str
    spacings: list[float]
    errors: list[float]
    order: float            # least-squares slope of ln(error) against ln(dx)
    measurements: list[Measurement]


def fit_order(spacings, errors) -> float:
    """Observed order p of error ~ C dx^p (least squares in log-log, :func:`sphrun.fits.convergence_order`)."""
    return convergence_order(spacings, errors)[0]


def convergence(name: str, out: Path, spacings=None, overrides: Optional[dict] = None, rerun: bool = False,
                on_progress=None) -> Convergence:
    """Run case ``name`` at each spacing and fit the observed order of convergence."""
    c = case(name)
    spacings = list(spacings or c.spacings)
    if len(spacings) < 2:
        raise SphrunError(f"{name}: a convergence study needs at least two spacings")
    ms = []
    for dx in spacings:
        ms.append(run_case(name, Path(out) / f"dx={dx:g}", {**(overrides or {}), "particles.spacing": dx},
                           rerun=rerun, on_progress=on_progress))
    errors = [m.error for m in ms]
    order = float("nan")
    if all(np.isfinite(errors)) and min(errors) > 0 and len(set(spacings)) > 1:
        order = fit_order(spacings, errors)
    conv = Convergence(name, spacings, errors, order, ms)
    convergence_figure(conv, Path(out) / f"{name}_convergence.png")
    return conv


def convergence_figure(conv: Convergence, path: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    dx = np.asarray(conv.spacings)
    ax.loglog(dx, conv.errors, "o-", color="tab:red", label=f"sphrun, observed order {conv.order:.2f}")
    if np.isfinite(conv.order):
        ax.loglog(dx, conv.errors[-1] * (dx / dx[-1]), "k:", label="order 1")
    ax.axhline(case(conv.case).tolerance, color="0.6", ls="--", label="tolerance")
    ax.set_xlabel("particle spacing dx")
    ax.set_ylabel(case(conv.case).metric)
    ax.set_title(f"{conv.case}: convergence")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --------------------------------------------------------------------- report
def table_rows(ms: list[Measurement]) -> list[list[str]]:
    rows = [["case", "particles", "dx", "metric", "error", "tolerance", "result", "wall [s]"]]
    for m in ms:
        rows.append([m.case, f"{m.particles:,}", f"{m.spacing:g}", m.metric, f"{m.error:.4g}",
                     f"{m.tolerance:g}", ("pass" if m.passed else "FAIL") if m.status == "completed"
                     else m.status, f"{m.wall_time:.1f}" if np.isfinite(m.wall_time) else "-"])
    return rows


def write_report(ms: list[Measurement], convs: list[Convergence], out: Path) -> Path:
    """validation.md: the table, the tolerances with their sources, the convergence
    slopes and the figures."""
    out = Path(out)
    rows = table_rows(ms)
    md = ["# sphrun validation", ""] + md_table(rows[0], rows[1:])
    md += ["", "## Tolerances", ""]
    for m in ms:
        c = case(m.case)
        md.append(f"- **{c.name}** ({c.reference}): {c.metric} <= {c.tolerance:g}. {c.tolerance_source}.")
        if m.details.get("fails"):
            md.append(f"  - checks failed: {'; '.join(m.details['fails'])}")
    if convs:
        md += ["", "## Convergence", "", "| case | spacings | errors | observed order |", "|---|---|---|---|"]
        for cv in convs:
            md.append(f"| {cv.case} | {', '.join(f'{s:g}' for s in cv.spacings)} | "
                      f"{', '.join(f'{e:.3g}' for e in cv.errors)} | {cv.order:.2f} |")
    md += ["", "## Figures", ""]
    for m in ms:
        fig = Path(m.run_dir) / f"{m.case}.png"
        if fig.exists():
            md.append(f"![{m.case}]({link(fig, out)})")
    for cv in convs:
        md.append(f"![{cv.case} convergence]({cv.case}/{cv.case}_convergence.png)")
    path = out / "validation.md"
    path.write_text("\n".join(md) + "\n")
    (out / "validation.json").write_text(json.dumps(
        {"cases": [m.to_dict() for m in ms],
         "convergence": [{"case": cv.case, "spacings": cv.spacings, "errors": cv.errors, "order": cv.order}
                         for cv in convs]}, indent=1, default=float))
    return path
