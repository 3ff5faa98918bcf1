r"""Probes: a fluid quantity read at a point (or over a sensor) during a run.

A probe (``probes:`` in a scene, :class:`sphrun.config.Probe`) reads the
pressure, density or velocity of the fluid at ``at``, every ``every`` seconds
(default ``time.end / 1000``), by the Shepard-normalised SPH interpolation of
the fluid particles f (boundary particles, ids >= ``n_fluid``, excluded):

.. math::

    q(\mathbf x) = \frac{\sum_f q_f \, W(|\mathbf x - \mathbf x_f|, h) \, V_f}
                        {\sum_f W(|\mathbf x - \mathbf x_f|, h) \, V_f},
    \qquad V_f = m_f / \rho_f,

with the scene's kernel (:mod:`sphrun.kernels`) and its smoothing length
h = ``kernel.hdx`` dx.  Shepard 1968 (*A two-dimensional interpolation function
for irregularly-spaced data*, Proc. ACM national conference); in SPH the
normalised (zeroth-order corrected) interpolant of Randles & Libersky 1996
(Comput. Methods Appl. Mech. Engrg. 139).  It reproduces a constant exactly,
and a linear field exactly where the support is full and symmetric (the
weighted centroid of the neighbours is the point itself); where the support is
cut by a wall or a free surface the centroid moves into the fluid and a linear
field is biased by up to about h |grad q| (2h |grad q| at worst).

With ``span`` the probe is a sensor: the value is the mean over ``points``
points evenly spread on the segment from at - span/2 to at + span/2 (one point:
its centre), over the points that have fluid within their support.  A point
with no fluid particle within its support (2h) reads NaN, and so does a sensor
none of whose points has (a *dry* probe).  With ``wet`` > 0 a point is dry
also where the kernel sum :math:`\Gamma(\mathbf x) = \sum_f W V_f` is below
``wet``: Gamma is 1 inside the fluid and about 1/2 at a wall's face, but a
lone particle at the edge of the support gives Gamma near 0 and, normalised,
all of the value (the first drops of a surge would read the pressure of the
corner they came from).

Two gauges read more than a value at a point:

* ``elevation`` (a line gauge): the free surface along the segment from
  at - span/2 (below) to at + span/2 (above), sampled at ``points`` points.
  The kernel sum :math:`\Gamma(\mathbf x) = \sum_f W V_f` is 1 inside the
  fluid (to the lattice's quadrature error) and about 1/2 on a flat free
  surface, so the surface is where Gamma falls through 1/2, between the last
  point from the bottom with Gamma >= 1/2 and the next (linear
  interpolation); the value is that point's vertical coordinate (y in 2D, z in
  3D) [m].  The same half-support criterion marks the surface in DualSPHysics'
  gauges and MeasureTool.  NaN where the bottom point is dry (Gamma < 1/2).
  Its resolution is about dx/2: a surface between two particle rows reads
  within a quarter of the spacing of the rows' mid-height.
* ``flux`` (a flux gauge): the mass flow rate through a section, the plane
  through ``at`` normal to ``normal`` within ``radius`` of ``at``:
  :math:`Q = \int \sum_f m_f\, (\mathbf u_f \cdot \mathbf n)\, W(\mathbf x - \mathbf x_f, h)\, dA`,
  the SPH estimate of the mass flux density rho u.n, not Shepard-normalised,
  on a grid of pitch dx/2 over the section (a segment in 2D, a disc in 3D,
  the point in 1D) summed with equal weights that add up to the section's
  area.  Without the normalisation a particle that crosses a section wider
  than its support passes exactly its mass (the kernel integrates to one
  across the plane), where a normalised value would read the full flux up to
  2h before a front and after a tail.  Units kg s-1 in 3D, kg s-1 m-1 in 2D
  (per unit depth), kg s-1 m-2 in 1D.  Being an interpolation of the flow, not
  a count of particles that crossed, it needs no state between samples (a
  resumed run continues it exactly); the mass that passed is its time
  integral.

Probes need one smoothing length: a scene with ``kernel.adaptive: true`` and
probes is refused (:func:`check_probes`) rather than sampled with a wrong h.

In ``trajectory.h5`` each probe is a group ``/probes/<name>`` (layout:
:mod:`sphrun.h5layout`) with datasets ``step`` (int64), ``time`` (float64,
unit s) and ``value`` (float64: ``(k,)`` for pressure and density, ``(k, D)``
for velocity; its ``unit`` attribute Pa, kg m-3 or m s-1) and attributes
``quantity``, ``at``, ``span`` (zeros for a point probe), ``points``, ``every``
and ``smoothing_length``.  :func:`read_probes` reads them back.  The probes are
not observables: ``/observables`` holds the engine's per-step columns only.

Sampling schedule (:class:`Schedule`): at t = 0 and at the first step at or
after each multiple of ``every``; the run loop stops the engine there (it never
shortens a step to reach a stop time, so probes do not change the trajectory).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence, Union

import h5py
import numpy as np

from . import config as C
from . import h5layout as H
from .errors import ConfigError
from .integrity import open_for_reading, reading
from .kernels import KERNELS, SUPPORT, w as kernel_w

#: the simulation fields each quantity reads (besides position, density and mass), and the unit of its values
NEEDS = {"pressure": ("pressure",), "density": (), "velocity": ("velocity",), "elevation": (),
         "flux": ("velocity",)}
UNITS = {"pressure": H.UNITS["pressure"], "density": H.UNITS["density"], "velocity": H.UNITS["velocity"],
         "elevation": "m", "flux": "kg s-1"}
#: the unit of a flux by dimension (per unit depth in 2D, per unit area in 1D)
FLUX_UNITS = {1: "kg s-1 m-2", 2: "kg s-1 m-1", 3: "kg s-1"}

#: relative tolerance of "at or after" a sample time (the run loop's, and advance's, for frames)
_AT_OR_AFTER = 1.0 - 1e-12


@dataclass(frozen=True)
class ProbeSpec:
    """A probe as the run samples it: its config, sample points and resolved interval."""

    name: str
    quantity: str
    at: np.ndarray        # (D,)
    span: np.ndarray      # (D,), zeros for a point probe
    npoints: int
    every: float          # [s]
    points: np.ndarray    # (P, D) sample points
    normal: Optional[np.ndarray] = None   # flux: the section's unit normal
    weights: Optional[np.ndarray] = None  # flux: the area of the section each point stands for
    wet: float = 0.0      # the least kernel sum at which a point reads the fluid

    @property
    def components(self) -> int:
        """Values per sample: D for velocity, else 1."""
        return self.at.shape[0] if self.quantity == "velocity" else 1

    @property
    def unit(self) -> str:
        return FLUX_UNITS[self.at.shape[0]] if self.quantity == "flux" else UNITS[self.quantity]


def section_points(at: np.ndarray, normal: np.ndarray, radius: float, pitch: float) -> tuple[np.ndarray, np.ndarray]:
    """A flux section's sample points and the area each stands for: the point in
    1D (area 1); in 2D the midpoints of 2 radius / pitch equal pieces of the
    segment across ``normal``; in 3D the points of a square grid of ``pitch`` on
    the plane within the disc of ``radius`` (at least the centre), each weighted
    pi radius^2 / count, so the weights add up to the section's area."""
    d = at.shape[0]
    n = normal / np.linalg.norm(normal)
    if d == 1:
        return at[None, :], np.ones(1)
    if d == 2:
        t = np.array([-n[1], n[0]])
        k = max(1, int(math.ceil(2 * radius / pitch)))
        s = -radius + (np.arange(k) + 0.5) * (2 * radius / k)
        return at[None, :] + s[:, None] * t[None, :], np.full(k, 2 * radius / k)
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    k = max(1, int(math.ceil(radius / pitch)))
    g = np.arange(-k, k + 1) * (radius / k)
    u, v = np.meshgrid(g, g, indexing="ij")
    inside = u ** 2 + v ** 2 <= radius ** 2 * (1 + 1e-12)
    u, v = u[inside], v[inside]
    pts = at[None, :] + u[:, None] * t1[None, :] + v[:, None] * t2[None, :]
    return pts, np.full(pts.shape[0], math.pi * radius ** 2 / pts.shape[0])


def sample_points(probe: C.Probe) -> np.ndarray:
    """The points a probe reads, shape (P, D): ``at`` alone, or with ``span`` its
    ``points`` points evenly spread from at - span/2 to at + span/2 (both ends
    included; one point is the centre)."""
    at = np.asarray(probe.at, dtype=float)
    if probe.span is None:
        return at[None, :]
    span = np.asarray(probe.span, dtype=float)
    if probe.points == 1:
        return at[None, :]
    s = np.linspace(-0.5, 0.5, probe.points)
    return at[None, :] + s[:, None] * span[None, :]


def probe_every(probe: C.Probe, cfg: C.SceneConfig) -> float:
    """The sampling interval [s]: ``every``, default ``time.end / 1000``."""
    return float(probe.every) if probe.every is not None else cfg.time.end / 1000.0


def probe_specs(cfg: C.SceneConfig) -> list[ProbeSpec]:
    """The scene's probes, resolved (sample points, interval), in config order."""
    d = cfg.dimension
    out = []
    for p in cfg.probes:
        at = np.asarray(p.at, float)
        span = np.asarray(p.span if p.span is not None else [0.0] * d, float)
        if p.quantity == "flux":
            n = np.asarray(p.normal, float)
            pts, wts = section_points(at, n, float(p.radius or 0.0), 0.5 * cfg.particles.spacing)
            out.append(ProbeSpec(p.name, p.quantity, at, span, pts.shape[0], probe_every(p, cfg), pts,
                                 n / np.linalg.norm(n), wts))
        else:
            out.append(ProbeSpec(p.name, p.quantity, at, span, p.points, probe_every(p, cfg), sample_points(p),
                                 wet=float(p.wet)))
    return out


def check_probes(cfg: C.SceneConfig, source: str = "<config>") -> None:
    """Refuse what the sampler cannot do (ConfigError naming the key): probes in a
    scene with adaptive smoothing lengths (the interpolation uses one h)."""
    if cfg.probes and cfg.kernel.adaptive:
        raise ConfigError(source, "probes", "probes interpolate with one smoothing length: they cannot be "
                                            "used with kernel.adaptive: true")


# ------------------------------------------------------------------- interpolation
def shepard(points: np.ndarray, x: np.ndarray, vol: np.ndarray, q: np.ndarray, h: float, dim: int,
            kind: int, periods: Optional[np.ndarray] = None) -> np.ndarray:
    """Shepard-normalised interpolation sum_f q_f W_f V_f / sum_f W_f V_f at ``points``.

    points (P, D); x (N, D) particle positions; vol (N,) volumes m/rho; q (N,) or
    (N, C) values; ``kind`` a kernel code of :mod:`sphrun.kernels`; ``periods``
    (D,) the domain length along periodic axes and 0 elsewhere (minimum image).
    Returns (P,) or (P, C); NaN at a point with no particle within 2h.  The sums
    are numpy's (pairwise, in the order of x): the same inputs give the same bits."""
    dx = points[:, None, :] - x[None, :, :]                      # (P, N, D)
    if periods is not None and np.any(periods > 0):
        per = periods > 0
        L = periods[per]
        dx[..., per] -= L * np.round(dx[..., per] / L)
    r = np.sqrt(np.einsum("pnd,pnd->pn", dx, dx))
    return _normalised(kernel_w(r, h, dim, kind) * vol, q)


def _normalised(wv: np.ndarray, q: np.ndarray) -> np.ndarray:
    """sum_f q_f wv_pf / sum_f wv_pf for each point p, given the weights W V (P, N)
    and values q (N,) or (N, C); NaN where the weights sum to 0."""
    den = wv.sum(axis=1)
    if q.ndim == 1:
        num = (wv * q).sum(axis=1)
    else:
        num = (wv[:, :, None] * q).sum(axis=1)
        den = den[:, None]
    return np.divide(num, den, out=np.full(num.shape, np.nan), where=np.broadcast_to(den > 0.0, num.shape))


class ProbeSampler:
    """Samples a scene's probes from a :class:`sphrun.simulation.Simulation`.

    Built once per run: the sample points, the kernel, h and the periodic
    lengths are fixed.  Each call keeps, for each probe, the fluid particles in
    the box around its points widened by the support 2h (one pass over the
    positions, axis by axis), puts them in particle-id order (so a value does
    not depend on the engine's cell sorting), and evaluates the kernel for the
    (point, particle) pairs of every probe due in one call; the sums of
    :func:`shepard` are then taken per point over its own particles, so a
    probe's value depends on its own neighbours only.  The fields are read
    in the engine's order (:func:`engine_arrays`), which saves the reordering
    :meth:`Simulation.field` does for every particle."""

    def __init__(self, cfg: C.SceneConfig, specs: Optional[list[ProbeSpec]] = None, h: Optional[float] = None,
                 source: str = "<config>"):
        check_probes(cfg, source)
        self.specs = probe_specs(cfg) if specs is None else specs
        self.dim = cfg.dimension
        self.kind = KERNELS[cfg.kernel.kind]
        self.h = float(h) if h is not None else cfg.kernel.hdx * cfg.particles.spacing
        lengths = np.asarray(cfg.domain.hi, float) - np.asarray(cfg.domain.lo, float)
        periodic = np.asarray(cfg.domain.periodic or [False] * self.dim, bool)
        self.periods = np.where(periodic, lengths, 0.0)
        self._periodic = bool(np.any(self.periods > 0))
        self._wrap = np.where(self.periods > 0, self.periods, 1.0)
        reach = SUPPORT * self.h
        self._centre = [0.5 * (s.points.min(axis=0) + s.points.max(axis=0)) for s in self.specs]
        self._half = [0.5 * (s.points.max(axis=0) - s.points.min(axis=0)) + reach for s in self.specs]
        self._offsets = [s.points - c for s, c in zip(self.specs, self._centre)]
        self._tiles = [_tiles(off, reach) for off in self._offsets]

    def _near(self, cols: list[np.ndarray], i: int) -> np.ndarray:
        """Indices (engine order) of the particles within probe i's box, axis by axis."""
        c, half = self._centre[i], self._half[i]
        cand = None
        for k, col in enumerate(cols):
            if cand is not None:
                col = col[cand]
            L = self.periods[k]
            if L > 0:
                rel = col - c[k]
                inside = np.abs(rel - L * np.round(rel / L)) <= half[k]
            else:
                inside = (col >= c[k] - half[k]) & (col <= c[k] + half[k])
            cand = np.flatnonzero(inside) if cand is None else cand[inside]
        return cand

    def _weights(self, i: int, rel: np.ndarray) -> np.ndarray:
        """W of every (point, particle) pair of probe i, (P, n), for the particles at
        ``rel`` from its centre: evaluated tile by tile (:func:`_tiles`) for the
        particles in the tile's box widened by the support, 0 for the others (W is
        exactly 0 beyond its support, so the sums are those over every pair)."""
        off = self._offsets[i]
        w = np.zeros((off.shape[0], rel.shape[0]))
        for points, lo, hi in self._tiles[i]:
            near = np.flatnonzero(np.all((rel >= lo) & (rel <= hi), axis=1))
            if near.shape[0] == 0:
                continue
            dx = (off[points][:, None, :] - rel[None, near, :]).reshape(-1, self.dim)
            r = np.sqrt(np.einsum("md,md->m", dx, dx))
            w[np.ix_(points, near)] = kernel_w(r, self.h, self.dim, self.kind).reshape(points.shape[0], -1)
        return w

    def __call__(self, sim, which: Optional[Sequence[int]] = None) -> list[np.ndarray]:
        """The values of the probes ``which`` (default all), in that order: a float64
        array of shape () for pressure and density, (D,) for velocity."""
        which = list(range(len(self.specs)) if which is None else which)
        if not which:
            return []
        names = {"position", "density", "mass"}.union(*(NEEDS[self.specs[i].quantity] for i in which))
        ids, arr = engine_arrays(sim, names)
        nf = int(sim.n_fluid)
        x = arr["position"]
        cols = [np.ascontiguousarray(x[:, k]) for k in range(self.dim)]
        ws, vols, qs, lengths = [], [], [], []
        for i in which:
            near = self._near(cols, i)
            near = near[ids[near] < nf]                          # fluid only
            near = near[np.argsort(ids[near], kind="stable")]    # in particle-id order
            lengths.append(near.shape[0])
            if near.shape[0] == 0:
                continue
            rel = np.asarray(x[near], np.float64) - self._centre[i]
            if self._periodic:
                rel -= self.periods * np.round(rel / self._wrap)
            ws.append(self._weights(i, rel))   # (P, n)
            rho = np.asarray(arr["density"][near], np.float64)
            vols.append(np.asarray(arr["mass"][near], np.float64) / rho)
            spec = self.specs[i]
            if spec.quantity == "flux":  # rho u.n, so that W V q = W m u.n
                qs.append(rho * (np.asarray(arr["velocity"][near], np.float64) @ spec.normal))
            elif spec.quantity == "elevation":  # the kernel sum alone
                qs.append(None)
            else:
                qs.append(rho if spec.quantity == "density" else np.asarray(arr[spec.quantity][near], np.float64))
        out, j = [], 0
        for i, n in zip(which, lengths):
            spec = self.specs[i]
            shape = (spec.components,) if spec.quantity == "velocity" else ()
            if n == 0:
                out.append(np.array(0.0) if spec.quantity == "flux" else np.full(shape, np.nan))
                continue
            npt = self._offsets[i].shape[0]
            wv = ws[j] * vols[j]  # (P, n): W V of each point's particles
            q = qs[j]
            j += 1
            if spec.quantity == "elevation":
                out.append(np.array(surface_height(spec.points, wv.sum(axis=1))))
                continue
            if spec.quantity == "flux":  # sum_p A_p sum_f m_f (u_f . n) W_pf
                out.append(np.array(float(np.sum((wv * q).sum(axis=1) * spec.weights))))
                continue
            v = _normalised(wv, q)
            if spec.wet > 0.0:  # a point whose kernel sum is below wet is dry
                v[wv.sum(axis=1) < spec.wet] = np.nan
            if npt == 1:
                out.append(v[0])
                continue
            wet = ~np.isnan(v) if v.ndim == 1 else ~np.isnan(v[:, 0])
            out.append(v[wet].mean(axis=0) if wet.any() else np.full(shape, np.nan))
        return out


def _tiles(offsets: np.ndarray, reach: float, most: int = 4) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """A probe's points (``offsets`` from its centre) in tiles: boxes of side at
    least ``reach`` (the kernel's support) and at most ``most`` to an axis, as
    (the points' indices, the box's corners widened by ``reach``), so that a
    point's particles are looked for among those near its tile only."""
    lo, hi = offsets.min(axis=0), offsets.max(axis=0)
    side = np.maximum((hi - lo) / most, reach)
    cell = np.minimum(((offsets - lo) / side).astype(np.int64), most - 1)
    key = np.ravel_multi_index(cell.T, (most,) * offsets.shape[1])
    tiles = []
    for k in np.unique(key):
        points = np.flatnonzero(key == k)
        tiles.append((points, offsets[points].min(axis=0) - reach, offsets[points].max(axis=0) + reach))
    return tiles


def surface_height(points: np.ndarray, gamma: np.ndarray, level: float = 0.5) -> float:
    """The vertical coordinate (the last axis) where the kernel sum ``gamma``,
    given at ``points`` ordered from the bottom up, first falls below ``level``:
    linear between the last point at or above it and the next; the top point's
    height where none falls below; NaN where the bottom point is already below."""
    if gamma[0] < level:
        return math.nan
    below = np.flatnonzero(gamma < level)
    if below.size == 0:
        return float(points[-1, -1])
    j = int(below[0])
    f = (gamma[j - 1] - level) / (gamma[j - 1] - gamma[j])
    return float(points[j - 1, -1] + f * (points[j, -1] - points[j - 1, -1]))


def engine_arrays(sim, names) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(ids, {name: array}): the per-particle fields ``names`` (position, velocity,
    density, mass, pressure) in the engine's current order, with each row's particle
    id (:meth:`sphrun.simulation.Simulation.engine_field`).  An object without
    ``engine_field`` is read through its ``field`` method, in id order."""
    if not hasattr(sim, "engine_field"):
        arr = {n: sim.field(n) for n in names}
        return np.arange(arr["position"].shape[0]), arr
    return sim.ids, {n: sim.engine_field(n) for n in names}


def sample(sim, probes: Optional[Sequence[C.Probe]] = None) -> list[np.ndarray]:
    """The values of ``probes`` (default: the scene's) in ``sim``'s current state, one
    array per probe: shape () for pressure and density, (D,) for velocity (units:
    :data:`UNITS`).  See :class:`ProbeSampler`, which a run builds once."""
    cfg = sim.cfg if probes is None else sim.cfg.model_copy(update={"probes": list(probes)})
    return ProbeSampler(cfg, h=sim.h)(sim)


class Schedule:
    """When each probe is due: at the first step at or after each multiple k * every.

    After the step that reaches time t, probe j's next sample is the first
    k * every_j past t (within the run loop's tolerance), so the schedule
    follows from the time alone: a resumed run continues it exactly."""

    def __init__(self, specs: Sequence[ProbeSpec], t: float = 0.0):
        self.every = np.array([s.every for s in specs], float)
        self.k = np.array([self._next_k(e, t) for e in self.every], np.int64)

    @staticmethod
    def _next_k(every: float, t: float) -> int:
        k = max(0, int(math.floor(t / every)) - 1)
        while k * every * _AT_OR_AFTER <= t:
            k += 1
        return k

    def next_time(self) -> float:
        """The earliest next sample time (inf without probes)."""
        return float(np.min(self.k * self.every)) if self.every.size else math.inf

    def due(self, t: float) -> list[int]:
        """The probes due at time t (a step just reached it); moves them to their next time."""
        if not self.every.size:
            return []
        hit = np.flatnonzero(t >= self.k * self.every * _AT_OR_AFTER)
        for j in hit:
            self.k[j] = self._next_k(float(self.every[j]), t)
        return [int(j) for j in hit]


# ------------------------------------------------------------------- the file
def create_groups(f: h5py.File, specs: Sequence[ProbeSpec], h: float) -> dict[str, tuple]:
    """Create ``/probes/<name>`` for each spec that has no group yet; returns every
    spec's (step, time, value) datasets by name.  The probes are listed in the
    order they were created (the config's)."""
    if H.PROBES not in f:
        f.create_group(H.PROBES, track_order=True)
    out = {}
    for s in specs:
        path = H.probe(s.name)
        if path not in f:
            g = f.create_group(path)
            g.attrs[H.PROBE_QUANTITY] = s.quantity
            g.attrs[H.PROBE_AT] = s.at
            g.attrs[H.PROBE_SPAN] = s.span
            g.attrs[H.PROBE_POINTS] = np.int64(s.npoints)
            g.attrs[H.PROBE_EVERY] = float(s.every)
            g.attrs[H.PROBE_H] = float(h)
            g.create_dataset(H.STEP, (0,), maxshape=(None,), dtype=np.int64, chunks=(1024,))
            t = g.create_dataset(H.TIME, (0,), maxshape=(None,), dtype=np.float64, chunks=(1024,))
            t.attrs[H.UNIT] = "s"
            shape = (s.components,) if s.quantity == "velocity" else ()
            v = g.create_dataset(H.VALUE, (0, *shape), maxshape=(None, *shape), dtype=np.float64,
                                 chunks=(1024, *shape))
            v.attrs[H.UNIT] = s.unit
        out[s.name] = datasets(f, s.name)
    return out


def datasets(f: h5py.File, name: str) -> tuple[h5py.Dataset, h5py.Dataset, h5py.Dataset]:
    g = f[H.probe(name)]
    return g[H.STEP], g[H.TIME], g[H.VALUE]


def existing(f: h5py.File) -> dict[str, tuple]:
    """The (step, time, value) datasets of every probe in the file, by name, in the config's order."""
    if H.PROBES not in f:
        return {}
    return {name: datasets(f, name) for name in f[H.PROBES]}


def append(ds: tuple, steps: Sequence[int], times: Sequence[float], values: Sequence[np.ndarray]) -> None:
    """Append rows to one probe's (step, time, value) datasets."""
    k = len(steps)
    if not k:
        return
    st, tm, va = ds
    n = st.shape[0]
    for d, rows in ((st, np.asarray(steps, np.int64)), (tm, np.asarray(times, np.float64)),
                    (va, np.asarray(values, np.float64).reshape(k, *va.shape[1:]))):
        d.resize(n + k, axis=0)
        d[n:] = rows


def truncate(ds: tuple, last_step: int) -> int:
    """Drop one probe's rows after step ``last_step`` (a resume); returns the rows kept."""
    st = ds[0]
    keep = int(np.searchsorted(st[...], last_step, side="right"))
    for d in ds:
        d.resize(keep, axis=0)
    return keep


def read_probes(source: Union[str, Path, h5py.File, h5py.Group]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every probe of a run: name -> (time [s], value), value (k,) or (k, D) in the
    probe's unit (the ``unit`` attribute of ``/probes/<name>/value``: Pa, kg m-3,
    m s-1).  ``source``: a trajectory file, its run folder, or an open h5py file."""
    if isinstance(source, (h5py.File, h5py.Group)):
        return {name: (t[...], v[...]) for name, (_, t, v) in existing(source).items()}
    path = Path(source)
    if path.is_dir():
        path = path / "trajectory.h5"
    with reading(path), open_for_reading(path) as f:   # (a run may be writing it: see open_for_reading)
        return read_probes(f)
