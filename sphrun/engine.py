"""The compiled SPH engine, built for the terms a scene switches on.

A scene's physics terms (dimension, density mode, EOS, artificial viscosity,
viscosity, gravity, buoyancy, pushes, walls, energy equation) form an
:class:`EngineSpec`.  For each spec, sphrun writes a small Python module that
starts with the switches as module constants followed by the engine body
(``engine_template.pyt``), and imports it.  numba treats module globals as
compile-time constants, so a disabled term is absent from the machine code,
not skipped by a branch per pair; ``cache=True`` keeps each variant's machine
code on disk, shared by every run with the same spec.

:class:`Simulation` owns the struct-of-arrays state of one run and drives the
compiled ``initialize``/``advance`` functions; it holds no global state, so many
runs can share one process.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
import tempfile
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from types import ModuleType
from typing import Optional

import numpy as np

from . import config as C
from . import layout as L
from .boundaries import Walls, build_walls
from .eos import IDEAL_GAS, TAIT
from .kernels import CUBIC_SPLINE, KERNELS, SUPPORT, sigma
from .neighbors import make_grid, periodic_flags
from .scenes import ParticleSet


@dataclass(frozen=True)
class EngineSpec:
    """Compile-time switches of an engine variant."""

    dim: int
    summation: bool
    energy: bool
    eos: int
    av: bool
    visc: bool
    gravity: bool
    buoyancy: bool
    temp_field: bool
    external: bool
    walls: bool
    periodic: tuple[bool, bool, bool] = (False, False, False)
    transport: bool = False
    kernel: int = CUBIC_SPLINE
    boundary_particles: bool = False
    adaptive_h: bool = False
    float32: bool = False

    @classmethod
    def from_config(cls, cfg: C.SceneConfig, n_walls: int) -> "EngineSpec":
        ph = cfg.physics
        buoy = ph.buoyancy is not None
        return cls(
            dim=cfg.dimension,
            summation=ph.density == "summation",
            energy=bool(ph.energy_equation),
            eos=IDEAL_GAS if isinstance(cfg.material.eos, C.IdealGas) else TAIT,
            av=ph.artificial_viscosity is not None,
            visc=ph.viscosity is not None,
            gravity=ph.gravity is not None,
            buoyancy=buoy,
            temp_field=buoy and not ph.energy_equation,
            external=len(ph.external_forces) > 0,
            walls=n_walls > 0,
            periodic=tuple(bool(f) for f in periodic_flags(cfg.domain.periodic, cfg.dimension)),
            transport=ph.transport_velocity is not None,
            kernel=KERNELS[cfg.kernel.kind],
            boundary_particles=any(b.boundary for b in cfg.particles.blocks),
            adaptive_h=cfg.kernel.adaptive,
            float32=cfg.run.precision == "float32",
        )

    @property
    def needs_velocity(self) -> bool:
        """Do the pair terms use the predicted velocity (AV, viscosity, continuity, energy,
        transport velocity)?"""
        return self.av or self.visc or not self.summation or self.energy or self.transport

    def terms(self) -> list[tuple[str, str, str]]:
        """(term, paper equation, formula) of every term this variant computes."""
        out = [
            ("kernel: cubic B-spline", "eqs. 3-4",
             f"W = sigma/h^{self.dim} {{1 - 3/2 s^2 + 3/4 s^3 | 1/4 (2 - s)^3}}, s = r/h, support 2h")
            if self.kernel == CUBIC_SPLINE else
            ("kernel: Wendland C2", "Dehnen & Aly 2012",
             f"W = sigma/h^{self.dim} " + ("t^3 (3/2 q + 1)" if self.dim == 1 else "t^4 (2 q + 1)")
             + ", t = 1 - q/2, q = r/h, support 2h"),
            ("density: summation", "eq. 2", "rho_i = sum_j m_j W_ij") if self.summation else
            ("density: continuity", "eq. 15", "drho_i/dt = sum_j m_j u_ij . grad_i W_ij"),
            ("eos: ideal gas", "eqs. 10, 18", "p = (gamma - 1) rho E, c = sqrt(gamma p / rho)")
            if self.eos == IDEAL_GAS else
            ("eos: Tait stiff gas", "eq. 11",
             "p = p0 ((rho/rho0)^gamma - 1), p0 = rho0 c0^2/gamma, c^2 = c0^2 (rho/rho0)^(gamma-1)"),
            ("momentum: pressure gradient", "eqs. 13-14",
             "du_i/dt = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2" + (" + Pi_ij" if self.av else "")
             + ") grad_i W_ij"),
        ]
        if self.av:
            out.append(("artificial viscosity: Monaghan", "eq. 17",
                        "Pi_ij = (-alpha cbar mu_ij + beta mu_ij^2)/rhobar, mu_ij = h u_ij.r_ij/(r^2 + eta^2), "
                        "u_ij.r_ij < 0"))
        if self.energy:
            out.append(("thermal energy equation", "eq. 16",
                        "dE_i/dt = 1/2 sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2 + Pi_ij) u_ij . grad_i W_ij"))
        if self.visc:
            out.append(("viscosity: Morris et al. 1997", "eq. 19",
                        "du_i/dt += sum_j m_j (mu_i + mu_j)/(rho_i rho_j) r_ij.grad_i W_ij/(r^2 + eta^2) u_ij"))
        if self.gravity:
            out.append(("gravity", "eq. 7", "du_i/dt += g"))
        if self.buoyancy:
            out.append(("buoyancy: Foster and Metaxas 1997", "eq. 20",
                        "du_i/dt += -beta (T_i - T0) g, T = " + ("E / cv" if self.energy else "per-particle T")))
        if self.external:
            out.append(("scripted pushes", "eq. 14 (F)", "du_i/dt += a_k inside box k during [t0_k, t1_k]"))
        if self.walls:
            out.append(("boundaries: point/plane collision", "section IV-D",
                        "d = (P - X).n < 0: P -= (1 + e) d n, V_N -> -e V_N, V_T -> (1 - f) V_T"))
        if self.adaptive_h:
            out.append(("adaptive smoothing length", "Monaghan 1992; Price 2012",
                        "h_i = hdx (m_i/rho_i)^(1/D) from the last step's density; W_ij = (W(h_i) + W(h_j))/2"))
        if self.boundary_particles:
            out.append(("boundary particles: Adami, Hu & Adams 2012", "their eq. 27",
                        "fixed; p_w = (sum_f p_f W_wf + g . sum_f rho_f r_wf W_wf) / sum_f W_wf, u_w = 0"))
        if self.transport:
            out.append(("transport velocity: Adami, Hu & Adams 2013", "their eqs. 13-14",
                        "x += dt (u + dt/2 a_b), a_b,i = -(p_b/m_i) sum_j (V_i^2 + V_j^2) grad_i W_ij, V = m/rho "
                        "(without their artificial-stress term)"))
        if any(self.periodic):
            axes = ", ".join("xyz"[k] for k in range(self.dim) if self.periodic[k])
            out.append((f"boundaries: periodic along {axes}", "nearest image",
                        "r_ij -> r_ij - L round(r_ij / L); x -> lo + (x - lo) mod L after the drift"))
        if self.float32:
            out.append(("precision: float32 particle arrays", "-",
                        "state and scratch stored as float32; pair sums, parameters, observables in float64"))
        out.append(("integrator: leap-frog kick-drift-kick", "eqs. 21-22",
                    "u += dt/2 a; x += dt u; predict u, rho, E (eq. 22); rates; u += dt/2 a"))
        return out

    def active_terms(self) -> list[str]:
        """Names of the terms this variant computes, for output files and reports."""
        return [f"{name} ({eq})" for name, eq, _ in self.terms()]

    def fields(self) -> list[str]:
        """Per-particle arrays this variant carries."""
        f = ["position", "velocity", "acceleration", "density", "mass", "pressure", "sound_speed"]
        if not self.summation:
            f.append("density rate")
        if self.energy:
            f += ["internal_energy", "internal_energy rate"]
        if self.temp_field:
            f.append("temperature")
        if self.walls:
            f.append("position before the drift (walls)")
        if self.needs_velocity:
            f.append("predicted velocity")
        if self.transport:
            f.append("transport-velocity acceleration")
        return f

    def header(self) -> str:
        c = {
            "DIM": self.dim,
            "SUMMATION": self.summation,
            "CONTINUITY": not self.summation,
            "ENERGY": self.energy,
            "EOS": self.eos,
            "AV": self.av,
            "VISC": self.visc,
            "GRAVITY": self.gravity,
            "BUOYANCY": self.buoyancy,
            "TEMP_FIELD": self.temp_field,
            "EXTERNAL": self.external,
            "WALLS": self.walls,
            "PER_X": self.periodic[0],
            "PER_Y": self.periodic[1],
            "PER_Z": self.periodic[2],
            "TRANSPORT": self.transport,
            "KERNEL": self.kernel,
            "BPART": self.boundary_particles,
            "VARH": self.adaptive_h,
            "FLOAT32": self.float32,
        }
        lines = [f"# sphrun engine variant {asdict(self)}", "# generated file: do not edit"]
        lines += [f"{k} = {v!r}" for k, v in c.items()]
        return "\n".join(lines) + "\n"


def cache_dir() -> Path:
    """Where generated engine modules (and their numba cache) live."""
    env = os.environ.get("SPHRUN_CACHE_DIR")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "sphrun"
    path = base / "engines"
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.touch()
        probe.unlink()
    except OSError:
        path = Path(tempfile.gettempdir()) / f"sphrun-engines-{os.getuid()}"
        path.mkdir(parents=True, exist_ok=True)
    return path


_loaded: dict[EngineSpec, ModuleType] = {}
_ENGINE_DEPS = ("kernels.py", "eos.py", "neighbors.py", "boundaries.py", "layout.py")


def engine_module(spec: EngineSpec) -> ModuleType:
    """The compiled engine module for ``spec`` (generated once, cached on disk)."""
    mod = _loaded.get(spec)
    if mod is not None:
        return mod
    pkg = resources.files("sphrun")
    body = pkg.joinpath("engine_template.pyt").read_text()
    source = spec.header() + body
    # numba's cache does not notice changes in called functions: key the module
    # on the source of everything the engine calls as well
    h = hashlib.sha256(source.encode())
    for dep in _ENGINE_DEPS:
        h.update(pkg.joinpath(dep).read_bytes())
    digest = h.hexdigest()[:16]
    name = f"sphrun_engine_{digest}"
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        # write atomically: concurrent runs (sweeps) may generate the same variant
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(source)
        os.replace(tmp, path)
    spec_ = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec_)
    sys.modules[name] = mod
    spec_.loader.exec_module(mod)
    _loaded[spec] = mod
    return mod


def neighbour_list_entries(cfg: C.SceneConfig) -> float:
    """Expected neighbour-list entries per particle, with room for 25 % compression:
    the particles of spacing dx within (1 + skin) 2h, h = hdx dx."""
    d = cfg.dimension
    r = (1.0 + cfg.run.neighbour_skin) * SUPPORT * cfg.kernel.hdx
    ball = {1: 2.0 * r, 2: math.pi * r * r, 3: 4.0 / 3.0 * math.pi * r**3}[d]
    return 1.25 * ball + 1.0  # and a spare slot


def bytes_per_particle(spec: EngineSpec, list_entries: float = 0.0) -> int:
    """Engine memory per particle (state, rates, scratch, grid, and a neighbour
    list of ``list_entries`` per particle), in bytes."""
    d = spec.dim
    f8 = 4 if spec.float32 else 8            # bytes of a real number
    state = 3 * d * f8 + 2 * f8 + 2 * 8      # x, v, a; rho, m; ids, cell
    if not spec.summation:
        state += f8                           # drho
    if spec.energy:
        state += 2 * f8                       # E, dE
    if spec.temp_field:
        state += f8                           # T
    scratch = 4 * f8 + 4 + 8                  # rhop, p, c, p/rho^2; nnb; order
    if spec.walls:
        scratch += d * f8                     # xo: positions before the drift
    if spec.needs_velocity:
        scratch += d * f8                     # vp: predicted velocity
    if spec.energy:
        scratch += f8                         # Ep
    if spec.transport:
        scratch += d * f8                     # ab: transport-velocity acceleration
    if spec.adaptive_h:
        scratch += 4 * f8                     # hk: 1/h, sigma/h^D, sigma/h^(D+1), h
    scratch += d * f8 + 8                     # xref, list offsets
    return 2 * state + scratch + 4 * math.ceil(list_entries)  # state is double-buffered for the reorder


@dataclass
class StepReport:
    """What one call to :meth:`Simulation.advance` did."""

    steps: int
    status: int
    particle: int  # sorted index at fault, -1 if none
    obs: np.ndarray  # (steps, N_OBS)


class Simulation:
    """State and compiled engine of one run."""

    def __init__(self, cfg: C.SceneConfig, particles: ParticleSet, walls: Optional[Walls] = None,
                 source: str = "<config>", obs_rows: int = 4096):
        self.cfg = cfg
        self.walls = walls if walls is not None else build_walls(cfg, source)
        self.spec = EngineSpec.from_config(cfg, self.walls.count)
        self.engine = engine_module(self.spec)
        d = cfg.dimension
        n = particles.n
        self.n = n
        self.dim = d
        sp = self.spec
        f8 = np.float32 if sp.float32 else np.float64  # particle arrays; parameters stay float64

        def arr(size, *shape, dtype=f8):
            return np.zeros((size, *shape) if size else (0, *shape), dtype=dtype)

        x = np.ascontiguousarray(particles.x, dtype=f8)
        v = np.ascontiguousarray(particles.v, dtype=f8)
        rho = particles.rho.astype(f8).copy()
        E = particles.energy.astype(f8).copy() if sp.energy else arr(0)
        T = particles.temperature.astype(f8).copy() if sp.temp_field else arr(0)
        m = particles.mass.astype(f8).copy()
        ids = np.arange(n, dtype=np.int64)
        a = arr(n, d)
        drho = arr(0 if sp.summation else n)
        dE = arr(n if sp.energy else 0)
        cell = np.zeros(n, np.int64)
        self.S = (x, v, rho, E, T, m, ids, a, drho, dE, cell)
        self.B = tuple(np.empty_like(q) for q in self.S)  # reorder buffer

        h = cfg.kernel.hdx * cfg.particles.spacing
        self.h = h
        self.h_max = h
        if sp.adaptive_h:
            vol = particles.mass / particles.rho
            h0 = cfg.kernel.hdx * vol ** (1.0 / d)
            self.h_max = cfg.kernel.h_max or 2.0 * float(h0.max())
        reach = C.grid_reach(cfg)
        self.skin = cfg.run.neighbour_skin * SUPPORT * self.h_max
        self.grid = make_grid(cfg.domain.lo, cfg.domain.hi, SUPPORT * self.h_max + self.skin,
                              max_cells=max(8 * n, 1 << 16) * reach**d,
                              reach=reach, periodic=cfg.domain.periodic)
        nblk = max(1, -(-n // self.engine.BLOCK))
        self.K = (arr(n if sp.walls else 0, d), arr(n if sp.needs_velocity else 0, d), rho.copy(), E.copy(),
                  arr(n), arr(n), arr(n), np.zeros(n, np.int32), np.zeros((nblk, self.engine.N_PART)),
                  arr(n if sp.transport else 0, d), arr(n if sp.adaptive_h else 0, 4))
        g = self.grid
        self.G = (g.lo, np.asarray(cfg.domain.hi, np.float64), g.inv_cell, g.ncell,
                  np.zeros(g.total + 1, np.int64), np.zeros(g.total, np.int64), np.zeros(n, np.int64))
        # neighbour list: offsets, entries (grown by the engine when needed), positions at its build
        self.ns = np.zeros(n + 1, np.int64)
        self.nb = np.zeros(max(16, int(n * neighbour_list_entries(cfg))), np.int32)
        self.xref = arr(n, d)
        self.relist = False  # set where the state is replaced (restore): advance rebuilds the list first
        self.W = self.walls.as_tuple()
        pushes = cfg.physics.external_forces
        self.X = (
            np.array([f.lo for f in pushes], np.float64).reshape(-1, d),
            np.array([f.hi for f in pushes], np.float64).reshape(-1, d),
            np.array([f.t_start for f in pushes], np.float64),
            np.array([f.t_end for f in pushes], np.float64),
            np.array([f.acceleration for f in pushes], np.float64).reshape(-1, d),
        )
        self.prm = self._params(h)
        if sp.adaptive_h:
            self.prm[L.P_HDX] = cfg.kernel.hdx
            self.prm[L.P_HMAX] = self.h_max
            self.prm[L.P_SIGMA] = sigma(d, KERNELS[cfg.kernel.kind])
            self.prm[L.P_SUPPORT2] = (SUPPORT * self.h_max) ** 2
        self.prm[L.P_SKIN] = self.skin
        self.prm[L.P_LIST2] = (math.sqrt(self.prm[L.P_SUPPORT2]) + self.skin) ** 2
        self.n_fluid = particles.fluid
        self.prm[L.P_NFLUID] = particles.fluid
        self.sc = np.zeros(3)  # t, next dt, next dt's limit
        self.warnings = np.zeros((L.N_STATUS, 3))  # per check: count, first time, first particle
        self.obs = np.zeros((obs_rows, L.N_OBS))
        self.step = 0
        self.initialized = False

    # -- parameters -------------------------------------------------------------
    def _params(self, h: float) -> np.ndarray:
        cfg = self.cfg
        d = cfg.dimension
        prm = np.zeros(L.N_PRM)
        prm[L.P_H] = h
        prm[L.P_SUPPORT2] = (SUPPORT * h) ** 2
        kind = KERNELS[cfg.kernel.kind]
        prm[L.P_WNORM] = sigma(d, kind) / h**d
        prm[L.P_GNORM] = sigma(d, kind) / h ** (d + 1)
        mat = cfg.material
        prm[L.P_RHO0] = mat.rho0
        prm[L.P_GAMMA] = mat.eos.gamma
        if isinstance(mat.eos, C.Tait):
            prm[L.P_C0] = mat.eos.c0
            prm[L.P_P0] = mat.rho0 * mat.eos.c0**2 / mat.eos.gamma
        prm[L.P_PERIOD:L.P_PERIOD + d] = np.asarray(cfg.domain.hi) - np.asarray(cfg.domain.lo)
        ph = cfg.physics
        if ph.artificial_viscosity is not None:
            prm[L.P_ALPHA] = ph.artificial_viscosity.alpha
            prm[L.P_BETA] = ph.artificial_viscosity.beta
            prm[L.P_ETA2] = (ph.artificial_viscosity.eta * h) ** 2
        else:
            prm[L.P_ETA2] = (0.1 * h) ** 2
        if ph.viscosity is not None:
            prm[L.P_NU] = ph.viscosity.nu
        if ph.gravity is not None:
            prm[L.P_G:L.P_G + d] = ph.gravity
        if ph.buoyancy is not None:
            prm[L.P_BUOY_BETA] = ph.buoyancy.beta
            prm[L.P_T0] = ph.buoyancy.T0
        if ph.transport_velocity is not None:
            prm[L.P_PB] = ph.transport_velocity.background_pressure
        prm[L.P_CV] = mat.cv
        prm[L.P_DX] = cfg.particles.spacing
        tm = cfg.time
        prm[L.P_CFL] = tm.cfl
        prm[L.P_FORCE_C] = tm.force_factor
        prm[L.P_VISC_C] = tm.viscous_factor
        prm[L.P_DT_FIXED] = tm.dt if tm.dt is not None else 0.0
        prm[L.P_DT_MAX] = tm.dt_max if tm.dt_max is not None else tm.end / 10.0
        prm[L.P_T_END] = tm.end
        prm[L.P_CFL_MAX] = cfg.checks.cfl_max
        prm[L.P_RHO_FACTOR] = cfg.checks.density_factor or 0.0
        prm[L.P_E_GROWTH] = cfg.checks.energy_growth or 0.0
        for name in cfg.checks.warn:
            prm[L.P_WARN + L.CHECK_KEYS[name]] = 1.0
        return prm

    # -- driving ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.sc[0])

    @property
    def dt_next(self) -> float:
        return float(self.sc[1])

    def initialize(self) -> StepReport:
        """Sort, density, EOS, rates and the first dt at t = 0; compiles (or loads) the whole engine."""
        status, bad, self.nb = self.engine.initialize(self.S, self.B, self.K, self.G, self.X, self.ns, self.nb,
                                                      self.xref, self.prm, self.sc, self.obs)
        o = self.obs[0]
        self.prm[L.P_E0] = o[L.O_EKIN] + o[L.O_ETHERM] + o[L.O_EPOT]
        self.prm[L.P_E_SCALE] = max(abs(self.prm[L.P_E0]), o[L.O_EKIN], 1e-300)
        # a call that takes no step: compiles advance now, not inside the first timed chunk
        self.engine.advance(self.S, self.B, self.K, self.G, self.W, self.X, self.ns, self.nb, self.xref,
                            False, self.prm, self.sc,
                            float(self.sc[0]), 0, self.obs[1:], self.warnings)
        self.initialized = True
        return StepReport(0, int(status), int(bad), self.obs[:1].copy())

    def advance(self, t_stop: float, max_steps: int) -> StepReport:
        """Take steps until ``t_stop`` or ``max_steps`` (at most the obs buffer rows)."""
        if not self.initialized:
            self.initialize()
        max_steps = int(min(max_steps, self.obs.shape[0]))
        steps, status, bad, self.nb = self.engine.advance(
            self.S, self.B, self.K, self.G, self.W, self.X, self.ns, self.nb, self.xref, self.relist,
            self.prm, self.sc, float(t_stop), max_steps, self.obs, self.warnings)
        self.relist = False
        self.step += int(steps)
        return StepReport(int(steps), int(status), int(bad), self.obs[:steps].copy())

    # -- fields in particle-id order -------------------------------------------------
    def field(self, name: str) -> np.ndarray:
        """A per-particle field in the original particle order."""
        x, v, rho, E, T, m, ids, a, drho, dE, cell = self.S
        K = self.K
        src = {
            "position": x, "velocity": v, "density": rho, "mass": m, "acceleration": a,
            "pressure": K[4], "sound_speed": K[5], "neighbours": K[7],
        }
        if self.spec.energy:
            src["internal_energy"] = E
        if self.spec.buoyancy:
            src["temperature"] = E / self.cfg.material.cv if self.spec.energy else T
        data = src[name]
        out = np.empty_like(data)
        out[ids] = data
        return out

    @property
    def ids(self) -> np.ndarray:
        return self.S[6]

    STATE_NAMES = ("x", "v", "rho", "E", "T", "m", "ids", "a", "drho", "dE", "cell")

    def checkpoint(self) -> tuple[dict[str, np.ndarray], dict]:
        """The complete engine state (sorted order) and the step/time counters."""
        arrays = {name: arr for name, arr in zip(self.STATE_NAMES, self.S)}
        if self.spec.transport:
            arrays["ab"] = self.K[9]
        arrays["xref"] = self.xref  # the neighbour list is rebuilt from it exactly
        return arrays, {"time": float(self.sc[0]), "dt_next": float(self.sc[1]),
                        "limit_next": float(self.sc[2]), "step": int(self.step)}

    def restore(self, arrays: dict[str, np.ndarray], attrs: dict) -> None:
        """Continue from a checkpoint taken by :meth:`checkpoint` (after initialize)."""
        for name, arr in zip(self.STATE_NAMES, self.S):
            src = arrays[name]
            if src.shape != arr.shape or src.dtype != arr.dtype:
                raise ValueError(f"checkpoint array {name} has shape {src.shape}, expected {arr.shape}")
            arr[...] = src
        if self.spec.transport:
            self.K[9][...] = arrays["ab"]
        xref = arrays.get("xref")
        self.xref[...] = xref if xref is not None and xref.shape == self.xref.shape else self.S[0]
        self.sc[:] = (attrs["time"], attrs["dt_next"], attrs["limit_next"])
        self.step = int(attrs["step"])
        self.initialized = True
        self.relist = True  # the list of the checkpointed run, rebuilt from xref by the next advance

    def frame(self) -> dict[str, np.ndarray]:
        """The output fields of the current state, in particle-id order."""
        return {name: self.field(name) for name in self.frame_fields()}

    def nbytes_per_particle(self) -> float:
        """Bytes of per-particle arrays actually allocated, divided by N."""
        per = [a for a in (*self.S, *self.B, *self.K[:8], self.K[9], self.K[10], self.G[6], self.ns[:-1],
                           self.xref, self.nb)]
        return sum(a.nbytes for a in per) / self.n

    def frame_fields(self) -> list[str]:
        names = ["position", "velocity", "density", "pressure"]
        if self.spec.energy:
            names.append("internal_energy")
        if self.spec.buoyancy:
            names.append("temperature")
        return names
