"""Initial particle sets from a scene's particle blocks.

Blocks are lattices, uniform random boxes or explicit points.  Each block sets
its particles' velocity, density, thermal energy and temperature, with optional
random perturbations (the paper's "slightly different" initial state).  Masses
follow from the density and the volume per particle: rho dx^D on a lattice,
rho V / count in a random box.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from . import config as C
from .eos import tait_density, tait_hydrostatic_pressure
from .expressions import compile_formula
from .errors import ConfigError, SphrunError


@dataclass
class ParticleSet:
    """Initial particle fields, in particle-id order."""

    x: np.ndarray            # (N, D)
    v: np.ndarray            # (N, D)
    rho: np.ndarray          # (N,)
    energy: np.ndarray       # (N,) thermal energy per unit mass
    temperature: np.ndarray  # (N,)
    mass: np.ndarray         # (N,)
    block: np.ndarray        # (N,) index of the block each particle came from
    n_fluid: int = -1        # particles [n_fluid, N) are boundary particles; -1: none

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    @property
    def fluid(self) -> int:
        return self.n if self.n_fluid < 0 else self.n_fluid


_HUGE = 2**62  # more particles than any machine holds: counts are capped here


def _lattice_shape(lo, hi, dx) -> list[int]:
    # a small tolerance so that (hi - lo) / dx = 10 - 1e-15 still gives 10 layers
    out = []
    for l, h in zip(lo, hi):
        layers = (h - l) / dx + 1e-9
        out.append(max(1, int(math.floor(layers))) if layers < _HUGE else _HUGE)
    return out


#: row pitch / neighbour distance of a triangular lattice
_HEX_ROW = math.sqrt(3.0) / 2.0


def _hexagonal_shape(lo, hi, dx, periodic_rows: bool) -> list[int]:
    """(columns, rows) of a 2D triangular lattice in the box [lo, hi) with dx^2 of
    area per particle: neighbour distance a = dx (2/sqrt 3)^(1/2), rows sqrt(3)/2 a
    apart, each count rounded to the box (an even number of rows where they
    must tile a periodic axis)."""
    a = dx * math.sqrt(1.0 / _HEX_ROW)
    nx = max(1, int(round(min((hi[0] - lo[0]) / a, _HUGE))))
    rows = min((hi[1] - lo[1]) / (_HEX_ROW * a), _HUGE)
    ny = max(2, 2 * int(round(rows / 2.0))) if periodic_rows else max(1, int(round(rows)))
    return [nx, ny]


def _periodic_rows(cfg: C.SceneConfig, b: C.LatticeBlock) -> bool:
    """Whether a block's rows must tile a periodic y axis: it spans the whole domain in y."""
    per = cfg.domain.periodic or [False] * cfg.dimension
    return bool(per[1]) and abs(b.lo[1] - cfg.domain.lo[1]) < 1e-12 and abs(b.hi[1] - cfg.domain.hi[1]) < 1e-12


#: offsets of the four particles of a face-centred cubic cell, in cell units, a
#: quarter cell in from its faces (so that the cells tile a periodic box)
_FCC = np.array([[0.25, 0.25, 0.25], [0.75, 0.75, 0.25], [0.75, 0.25, 0.75], [0.25, 0.75, 0.75]])


def _fcc_shape(lo, hi, dx) -> list[int]:
    """Cells per axis of a face-centred cubic lattice in the box [lo, hi) with dx^3
    of volume per particle: cell side 4^(1/3) dx (four particles a cell), each
    count rounded to the box."""
    a = dx * 4.0 ** (1.0 / 3.0)
    return [max(1, int(round(min((h - l) / a, _HUGE)))) for l, h in zip(lo, hi)]


def lattice_count(cfg: C.SceneConfig, b: C.LatticeBlock) -> int:
    """How many particles a lattice block holds (without making them)."""
    dx = block_spacing(cfg, b)
    if b.arrangement == "hexagonal":
        return math.prod(_hexagonal_shape(b.lo, b.hi, dx, _periodic_rows(cfg, b)))
    if b.arrangement == "fcc":
        return 4 * math.prod(_fcc_shape(b.lo, b.hi, dx))
    return math.prod(_lattice_shape(b.lo, b.hi, dx))


def lattice_points(cfg: C.SceneConfig, b: C.LatticeBlock) -> tuple[np.ndarray, float]:
    """A lattice block's positions and volume per particle.  Square: cell centres
    dx apart from lo.  Hexagonal (2D): the triangular lattice of _hexagonal_shape,
    stretched by under half a column or row to fill the box, odd rows shifted
    by half a column (a quarter column in from each side).  fcc (3D): the cells
    of _fcc_shape stretched to fill the box.  Both tile a periodic box; their
    volume per particle is the box's over the count."""
    d = cfg.dimension
    dx = block_spacing(cfg, b)
    if b.arrangement == "hexagonal":
        nx, ny = _hexagonal_shape(b.lo, b.hi, dx, _periodic_rows(cfg, b))
        ax, ay = (b.hi[0] - b.lo[0]) / nx, (b.hi[1] - b.lo[1]) / ny
        i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
        x = np.stack([b.lo[0] + ax * (i + 0.25 + 0.5 * (j % 2)), b.lo[1] + ay * (j + 0.5)], axis=-1)
        return x.reshape(-1, 2), ax * ay
    if b.arrangement == "fcc":
        shape = _fcc_shape(b.lo, b.hi, dx)
        side = np.array([(h - l) / n for l, h, n in zip(b.lo, b.hi, shape)])
        cells = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).reshape(-1, 1, 3)
        x = np.asarray(b.lo) + side * (cells + _FCC[None, :, :])
        return x.reshape(-1, 3), float(np.prod(side)) / 4.0
    shape = _lattice_shape(b.lo, b.hi, dx)
    axes = [b.lo[k] + dx * (np.arange(shape[k]) + 0.5) for k in range(d)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d), dx**d


def block_spacing(cfg: C.SceneConfig, b: C.LatticeBlock) -> float:
    """A lattice block's spacing: its own, or spacing_factor x particles.spacing."""
    return b.spacing or cfg.particles.spacing * (b.spacing_factor or 1.0)


def mesh_fill(cfg: C.SceneConfig, b: C.MeshBlock, source: str, path: str) -> np.ndarray:
    """The lattice points inside a closed mesh (sphrun.meshes.fill_points); an open
    mesh or one with no lattice point inside is a ConfigError naming the block."""
    from .meshes import fill_points, load_mesh

    mesh = load_mesh(b.file, b.scale, b.offset, source, path + ".file")
    if not mesh.closed:
        raise ConfigError(source, path + ".file", f"{b.file} is not closed (watertight): it has no inside to fill")
    x = fill_points(mesh, cfg.particles.spacing)
    if x.shape[0] == 0:
        raise ConfigError(source, path + ".file", f"no lattice point of spacing {cfg.particles.spacing:g} m lies "
                                                  "inside the mesh (too thin, or scale it up)")
    return x


def count_particles(cfg: C.SceneConfig, source: str = "<config>") -> int:
    """Number of particles the scene will create (computed without allocating)."""
    total = 0
    for i, b in enumerate(cfg.particles.blocks):
        if isinstance(b, C.LatticeBlock):
            total += lattice_count(cfg, b)
        elif isinstance(b, C.RandomBlock):
            total += b.count
        elif isinstance(b, C.MeshBlock):
            total += mesh_fill(cfg, b, source, f"particles.blocks.{i}").shape[0]
        else:
            total += len(b.positions)
    return min(total, _HUGE)


def available_memory() -> int:
    """Bytes of memory available to this process (MemAvailable, else physical)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 1 << 62


def check_memory(n: int, bytes_per_particle: int, source: str) -> None:
    """Refuse, before allocating, a scene that will not fit in memory."""
    need = float(n) * bytes_per_particle
    have = float(available_memory())
    if need > 0.8 * have:
        raise SphrunError(
            f"{source}: particles: {n:,} particles need about {need / 2**30:.1f} GiB "
            f"({bytes_per_particle} B/particle), more than 80% of the {have / 2**30:.1f} GiB available"
        )


def _formula(text: str, x: np.ndarray, dim: int, source: str, key: str) -> np.ndarray:
    """A formula's value at every particle; a formula that cannot be evaluated or
    is not finite somewhere (overflow, division by zero) is a ConfigError naming ``key``."""
    shown = text.strip() if len(text.strip()) <= 60 else text.strip()[:57] + "..."
    try:
        value = compile_formula(text, dim)(x)
    except ValueError as exc:
        raise ConfigError(source, key, str(exc)) from None
    bad = np.flatnonzero(~np.isfinite(value))
    if bad.size:
        k = int(bad[0])
        raise ConfigError(source, key, f"'{shown}' is not finite at {bad.size:,} of {value.size:,} particles "
                                       f"(overflow or division by zero?), e.g. {value[k]} at {x[k].tolist()}")
    return value


def hydrostatic_pressure(cfg: C.SceneConfig, block, x: np.ndarray) -> np.ndarray:
    """Exact hydrostatic Tait pressure of a block at rest under gravity (eos.py):
    the free surface is the block's face opposite to gravity."""
    g = cfg.physics.gravity
    k = next(i for i, c in enumerate(g) if c != 0.0)
    depth = block.hi[k] - x[:, k] if g[k] < 0 else x[:, k] - block.lo[k]
    eos = cfg.material.eos
    p0 = cfg.material.rho0 * eos.c0**2 / eos.gamma
    return tait_hydrostatic_pressure(np.maximum(depth, 0.0), cfg.material.rho0, p0, eos.gamma, abs(g[k]))


def build_particles(cfg: C.SceneConfig, source: str = "<config>") -> ParticleSet:
    """Create the initial particles of a scene (deterministic for a given seed)."""
    rng = np.random.default_rng(cfg.seed)
    d = cfg.dimension
    mat = cfg.material
    eos = mat.eos
    parts = []
    for bi, b in enumerate(cfg.particles.blocks):
        path = f"particles.blocks.{bi}"
        if isinstance(b, C.LatticeBlock):
            dx = block_spacing(cfg, b)
            x, vol = lattice_points(cfg, b)
        elif isinstance(b, C.RandomBlock):
            lo = np.asarray(b.lo)
            hi = np.asarray(b.hi)
            x = lo + (hi - lo) * rng.random((b.count, d))
            vol = float(np.prod(hi - lo)) / b.count
            dx = vol ** (1.0 / d)
        elif isinstance(b, C.MeshBlock):
            dx = cfg.particles.spacing
            x = mesh_fill(cfg, b, source, path)
            vol = dx**d
        else:
            x = np.asarray(b.positions, dtype=float).reshape(-1, d)
            dx = cfg.particles.spacing
            vol = dx**d
        n = x.shape[0]
        if b.perturb.position > 0:
            x = x + b.perturb.position * dx * rng.uniform(-1.0, 1.0, x.shape)
        # velocity
        if isinstance(b, C.PointsBlock) and b.velocities is not None:
            v = np.asarray(b.velocities, dtype=float).reshape(-1, d)
        else:
            v = np.tile(np.asarray(b.velocity or [0.0] * d, dtype=float), (n, 1))
        fx = b.fields or C.Formulas()
        if fx.velocity is not None:
            v = np.stack([_formula(t, x, d, source, f"{path}.fields.velocity.{k}")
                          for k, t in enumerate(fx.velocity)], axis=1)
        if b.perturb.velocity > 0:
            v = v + b.perturb.velocity * rng.uniform(-1.0, 1.0, v.shape)
        # density, thermal energy, temperature
        rho = np.full(n, b.density if b.density is not None else mat.rho0)
        if fx.density is not None:
            rho = _formula(fx.density, x, d, source, f"{path}.fields.density")
            if not np.all(rho > 0):
                raise ConfigError(source, path + ".fields.density", "must be > 0 at every particle")
        given_p = None if b.pressure is None else np.full(n, float(b.pressure))
        if fx.pressure is not None:
            given_p = _formula(fx.pressure, x, d, source, f"{path}.fields.pressure")
        if isinstance(eos, C.Tait):
            p0 = mat.rho0 * eos.c0**2 / eos.gamma
            pressure = given_p
            if b.hydrostatic:
                pressure = hydrostatic_pressure(cfg, b, x)
            if b.perturb.pressure > 0:
                base = pressure if pressure is not None else p0 * ((rho / mat.rho0) ** eos.gamma - 1.0)
                pressure = base + b.perturb.pressure * p0 * rng.uniform(-1.0, 1.0, n)
            if pressure is not None:
                if np.any(pressure <= -p0):
                    key = ".perturb.pressure" if b.perturb.pressure > 0 else ".fields.pressure"
                    raise ConfigError(source, path + key, "pressure falls to -p0 or below somewhere")
                rho = tait_density(pressure, mat.rho0, p0, eos.gamma)
        given_t = None
        if fx.temperature is not None:
            given_t = _formula(fx.temperature, x, d, source, f"{path}.fields.temperature")
            if not np.all(given_t > 0):
                raise ConfigError(source, path + ".fields.temperature", "must be > 0 at every particle")
        if fx.energy is not None:
            energy = _formula(fx.energy, x, d, source, f"{path}.fields.energy")
            if not np.all(energy >= 0):
                raise ConfigError(source, path + ".fields.energy", "must be >= 0 at every particle")
        elif b.energy is not None:
            energy = np.full(n, b.energy)
        elif given_p is not None and isinstance(eos, C.IdealGas):
            if not np.all(given_p > 0):
                raise ConfigError(source, path + ".fields.pressure", "must be > 0 for an ideal gas")
            energy = given_p / ((eos.gamma - 1.0) * rho)
        elif given_t is not None and cfg.physics.energy_equation:
            energy = mat.cv * given_t
        elif b.temperature is not None and cfg.physics.energy_equation:
            energy = np.full(n, mat.cv * b.temperature)
        else:
            energy = np.full(n, mat.energy)
        if isinstance(eos, C.IdealGas) and b.perturb.pressure > 0:
            energy = energy * (1.0 + b.perturb.pressure * rng.uniform(-1.0, 1.0, n))
        if b.perturb.energy > 0:
            energy = energy * (1.0 + b.perturb.energy * rng.uniform(-1.0, 1.0, n))
        if isinstance(eos, C.IdealGas) and not np.all(energy > 0):
            raise ConfigError(source, path + ".energy",
                              "an ideal gas needs a thermal energy > 0 (give energy, pressure or material.energy)")
        temperature = np.full(n, b.temperature if b.temperature is not None else mat.temperature)
        if given_t is not None:
            temperature = given_t
        if isinstance(b, C.PointsBlock) and b.mass is not None:
            mass = np.full(n, b.mass)
        else:
            mass = rho * vol
        parts.append((x, v, rho, energy, temperature, mass, np.full(n, bi)))
    # fluid first, boundary particles last: the engine tells them apart by id
    boundary = [bool(b.boundary) for b in cfg.particles.blocks]
    n_fluid = sum(p[0].shape[0] for p, wall in zip(parts, boundary) if not wall)
    parts = [p for p, wall in zip(parts, boundary) if not wall] + [p for p, wall in zip(parts, boundary) if wall]
    cat = [np.concatenate([p[k] for p in parts]) for k in range(7)]
    ps = ParticleSet(x=cat[0].reshape(-1, d), v=cat[1].reshape(-1, d), rho=cat[2], energy=cat[3],
                     temperature=cat[4], mass=cat[5], block=cat[6].astype(np.int64),
                     n_fluid=n_fluid if any(boundary) else -1)
    lo = np.asarray(cfg.domain.lo)
    hi = np.asarray(cfg.domain.hi)
    outside = np.nonzero(np.any((ps.x < lo) | (ps.x > hi), axis=1))[0]
    if outside.size:
        k = int(outside[0])
        raise ConfigError(source, f"particles.blocks.{int(ps.block[k])}",
                          f"{outside.size} particle(s) start outside the domain, e.g. at {ps.x[k].tolist()}")
    return ps
