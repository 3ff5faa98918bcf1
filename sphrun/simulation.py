"""A run's driver: a scene translated into the engine's inputs, and the state it steps.

:func:`engine_inputs` is the one translation from a scene config to what the
compiled engine takes (:mod:`sphrun.engine`): the :class:`EngineSpec` of
switches, the immutable :data:`Params`, the pushes; the engine itself never
sees a config.  :class:`Simulation` owns the struct-of-arrays state of one run
(allocated from the registry's arrays) and drives the compiled
``initialize``/``advance`` functions; it holds no global state, so many runs
can share one process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import config as C
from .boundaries import Walls, build_walls
from .engine import codes as L
from .engine.build import CacheRefused, cache_holds, compiled_before, engine_module, source_of
from .engine.driver import AFTER, WARMS, signatures, stepper
from .engine.kernels import SUPPORT
from .engine.state import GridArrays, Pushes, Scratch, State
from .engine.terms import ARRAY, AV_SWITCH_CD, EngineSpec, Params, _lookup, pack_params, switches_of
from .errors import ConfigError, SphrunError
from .neighbours import make_grid
from .precompile import compile_in_child
from .scenes import ParticleSet


def engine_spec(cfg: C.SceneConfig) -> EngineSpec:
    """The switches of a scene, read through the registry's config keys."""
    return EngineSpec(**switches_of(cfg))


def largest_h(cfg: C.SceneConfig, particles: ParticleSet) -> float:
    """The largest smoothing length the grid must serve: h = hdx dx, or with
    adaptive h its cap (kernel.h_max, default twice the largest initial h)."""
    h = cfg.kernel.hdx * cfg.particles.spacing
    if not cfg.kernel.adaptive:
        return h
    vol = particles.mass / particles.rho
    h0 = cfg.kernel.hdx * vol ** (1.0 / cfg.dimension)
    return cfg.kernel.h_max or 2.0 * float(h0.max())


def engine_inputs(cfg: C.SceneConfig, particles: ParticleSet) -> tuple[EngineSpec, Params, Pushes]:
    """A scene as the engine takes it: switches, parameters and scripted pushes."""
    spec = engine_spec(cfg)
    d = cfg.dimension
    length = np.zeros(3)
    length[:d] = np.asarray(cfg.domain.hi) - np.asarray(cfg.domain.lo)
    prm = pack_params(spec, cfg, {"h_max": largest_h(cfg, particles), "n_fluid": particles.fluid,
                                  "length": [float(v) for v in length]})
    pushes = cfg.physics.external_forces
    X = Pushes(
        np.array([f.lo for f in pushes], np.float64).reshape(-1, d),
        np.array([f.hi for f in pushes], np.float64).reshape(-1, d),
        np.array([f.t_start for f in pushes], np.float64),
        np.array([f.t_end for f in pushes], np.float64),
        np.array([f.acceleration for f in pushes], np.float64).reshape(-1, d),
    )
    return spec, prm, X


def scene_parameters(cfg: C.SceneConfig, spec: EngineSpec) -> list[tuple[str, str, object, str]]:
    """(term, config key, value, unit) of every config value an active term reads (the
    time-step factors excepted: explain lists them with the limits), from the registry."""
    out = []
    for term in spec.active():
        if term.name == "integrator":
            continue
        keys = dict.fromkeys(p.key for p in term.params if p.key is not None and not p.key.startswith("@"))
        for key in keys:
            value = _lookup(cfg, key)
            if value is not None:
                out.append((term.name, key, value, next(p.unit for p in term.params if p.key == key)))
    return out


def neighbour_list_entries(cfg: C.SceneConfig) -> float:
    """Expected neighbour-list entries per particle, with room for 25 % compression:
    the particles of spacing dx within (1 + skin) 2h, h = hdx dx."""
    d = cfg.dimension
    r = (1.0 + cfg.run.neighbour_skin) * SUPPORT * cfg.kernel.hdx
    ball = {1: 2.0 * r, 2: math.pi * r * r, 3: 4.0 / 3.0 * math.pi * r**3}[d]
    return 1.25 * ball + 1.0  # and a spare slot


def _allocate(spec: EngineSpec, names, n: int, real) -> dict[str, np.ndarray]:
    """Zeroed per-particle arrays by name; an array the spec does not carry has length 0."""
    out = {}
    for name in names:
        a = ARRAY[name]
        dtype = {"real": real, "int64": np.int64, "int32": np.int32}[a.dtype]
        comps = () if a.comps == 1 else ((spec.dim,) if a.comps == "D" else (a.comps,))
        out[name] = np.zeros((n if spec.carries(name) else 0, *comps), dtype=dtype)
    return out


@dataclass
class StepReport:
    """What one call to :meth:`Simulation.advance` did."""

    steps: int
    status: int
    particle: int  # sorted index at fault, -1 if none
    obs: np.ndarray  # (steps, N_OBS)


def _grid(cfg: C.SceneConfig, prm, n: int, source: str):
    """The neighbour search's cell grid (sphrun.neighbours.make_grid): cells of the
    largest support 2 h_max plus the list's skin.  A periodic axis needs three
    cells (five with cells of h) so no particle meets two images of another."""
    reach = C.grid_reach(cfg)
    radius = SUPPORT * prm.h_max + prm.skin
    try:
        return make_grid(cfg.domain.lo, cfg.domain.hi, radius, max_cells=max(8 * n, 1 << 16) * reach ** cfg.dimension,
                         reach=reach, periodic=cfg.domain.periodic)
    except ValueError as exc:
        need = (2 * reach + 1) * radius / reach
        axis = next((k for k, per in enumerate(cfg.domain.periodic or []) if per and
                     cfg.domain.hi[k] - cfg.domain.lo[k] < need), None)
        if axis is None:  # the grid was coarsened to bound its memory
            raise ConfigError(source, "domain.periodic", f"{exc} (the grid was coarsened to bound its memory: "
                              "a smaller domain or fewer cells along the other axes)") from None
        raise ConfigError(source, "domain.periodic",
                          f"periodic axis {'xyz'[axis]} is {cfg.domain.hi[axis] - cfg.domain.lo[axis]:g} m long; "
                          f"the neighbour search needs at least {need:.4g} m ({2 * reach + 1} cells of "
                          f"2 h_max + skin = {radius:.4g} m{' / 2' if reach == 2 else ''}): lengthen the "
                          "domain or lower kernel.hdx / kernel.h_max") from None


class Simulation:
    """State and compiled engine of one run."""

    def __init__(self, cfg: C.SceneConfig, particles: ParticleSet, walls: Optional[Walls] = None,
                 source: str = "<config>", obs_rows: int = 4096):
        self.cfg = cfg
        self.walls = walls if walls is not None else build_walls(cfg, source)
        self.spec, self.params, self.X = engine_inputs(cfg, particles)
        self.grid = _grid(cfg, self.params, particles.n, source)  # before the compile: a bad scene fails at once
        try:
            self.engine = engine_module(self.spec)
        except CacheRefused as exc:
            raise SphrunError(str(exc)) from None
        self.engine_cached = compiled_before(self.engine)  # else initialize() compiles it
        sp = self.spec
        d = cfg.dimension
        n = particles.n
        self.n = n
        self.dim = d
        f8 = np.float32 if sp.float32 else np.float64  # particle arrays; Params stay float64 (cast where read)
        st = _allocate(sp, State._fields, n, f8)
        st["x"] = np.array(particles.x, dtype=f8, order="C")  # a copy: the engine sorts it in place
        st["v"] = np.array(particles.v, dtype=f8, order="C")
        st["rho"] = particles.rho.astype(f8).copy()
        if sp.carries("E"):
            st["E"] = particles.energy.astype(f8).copy()
        if sp.carries("T"):
            st["T"] = particles.temperature.astype(f8).copy()
        if sp.carries("al"):  # Morris & Monaghan's alpha starts at its maximum (it rises over a few
            av = cfg.physics.artificial_viscosity  # steps); Cullen & Dehnen's at its floor (it rises at once)
            start = av.switch.alpha_min if sp.av_switch == AV_SWITCH_CD else av.alpha
            st["al"] = np.full(n, start, dtype=f8)
        st["m"] = particles.mass.astype(f8).copy()
        st["ids"] = np.arange(n, dtype=np.int64)
        self.S = State(**st)
        self.B = State(*(np.empty_like(q) for q in self.S))  # reorder buffer
        nblk = max(1, -(-n // self.engine.BLOCK))
        sc = _allocate(sp, [f for f in Scratch._fields if f != "part"], n, f8)
        sc["rhop"] = self.S.rho.copy()
        sc["Ep"] = self.S.E.copy()
        self.K = Scratch(part=np.zeros((nblk, self.engine.N_PART)), **sc)
        prm = self.params
        self.h = prm.h
        self.h_max = prm.h_max
        self.skin = prm.skin
        g = self.grid
        self.G = GridArrays(g.lo, np.asarray(cfg.domain.hi, np.float64), g.inv_cell, g.ncell,
                            np.zeros(g.total + 1, np.int64), np.zeros(g.total, np.int64), np.zeros(n, np.int64))
        # neighbour list: offsets, entries (grown by the engine when needed), positions at its build
        self.ns = np.zeros(2 * n + 2, np.int64)  # list starts, room's end, ends, flag (build_list)
        self.nb = np.zeros(max(16, int(n * neighbour_list_entries(cfg))), np.int32)
        self.xref = np.zeros((n, d), f8)
        self.relist = False  # set where the state is replaced (restore): advance rebuilds the list first
        self.W = self.walls.as_tuple()
        if sp.float32:  # what the pair loops read besides the particles: float32 arithmetic there
            self.W = self.W._replace(**{f: getattr(self.W, f).astype(np.float32) for f in
                                        ("mirror_point", "mirror_normal", "image_map", "image_shift")})
            self.X = self.X._replace(acceleration=self.X.acceleration.astype(np.float32))
        self.n_fluid = particles.fluid
        self.counters = np.zeros(L.N_COUNTERS)
        self.warnings = np.zeros((L.N_STATUS, 3))  # per check: count, first time, first particle id
        self.obs = np.zeros((obs_rows, L.N_OBS))
        self.step = 0
        self.initialized = False

    @property
    def prm(self) -> np.ndarray:
        """The parameters as one float64 vector, in the order of Params' fields (a copy)."""
        return np.array(self.params, dtype=np.float64)

    # -- driving ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.counters[L.C_TIME])

    @property
    def dt_next(self) -> float:
        return float(self.counters[L.C_DT_NEXT])

    def initialize(self) -> StepReport:
        """Sort, density, EOS, rates and the first dt at t = 0; compiles (or loads) the
        whole engine.  A variant not in the cache yet is compiled in a child process
        and loaded from the cache (sphrun.precompile): the code a later run or a
        resume loads, bit for bit."""
        cnt = self.counters
        args = (self.S, self.B, self.K, self.G, self.W, self.X, self.ns, self.nb, self.xref, False, self.params,
                cnt, float(cnt[L.C_TIME]), 0, self.obs, self.warnings, True)
        sigs = signatures(self.engine, args)
        # what the cache lacks (what it holds is not loaded in the children only to be loaded here
        # again), and the warm functions of those
        todo = {name for name in sigs if name not in WARMS and not cache_holds(self.engine, name, sigs[name])}
        todo |= {name for name, target in WARMS.items() if target in todo}
        if todo:
            compile_in_child(self.engine, source_of(self.engine), {n: s for n, s in sigs.items() if n in todo},
                             AFTER, tuple(WARMS))
        self._advance, self._parts = stepper(self.engine, sigs)
        _, status, bad, self.nb = self._advance(*args, *self._parts)
        o = self.obs[0]
        cnt[L.C_E0] = o[L.O_EKIN] + o[L.O_ETHERM] + o[L.O_EPOT]
        cnt[L.C_E_SCALE] = max(abs(cnt[L.C_E0]), o[L.O_EKIN], 1e-300)
        self.initialized = True
        return StepReport(0, int(status), int(bad), self.obs[:1].copy())

    def advance(self, t_stop: float, max_steps: int) -> StepReport:
        """Take steps until ``t_stop`` or ``max_steps`` (at most the obs buffer rows)."""
        if not self.initialized:
            self.initialize()
        max_steps = int(min(max_steps, self.obs.shape[0]))
        steps, status, bad, self.nb = self._advance(
            self.S, self.B, self.K, self.G, self.W, self.X, self.ns, self.nb, self.xref, self.relist,
            self.params, self.counters, float(t_stop), max_steps, self.obs, self.warnings, False, *self._parts)
        self.relist = False
        self.step += int(steps)
        return StepReport(int(steps), int(status), int(bad), self.obs[:steps].copy())

    def raise_energy_scale(self, kinetic: float) -> None:
        """Make the energy check's scale at least ``kinetic`` (a resumed run: the
        largest kinetic energy of the steps before the checkpoint)."""
        self.counters[L.C_E_SCALE] = max(self.counters[L.C_E_SCALE], kinetic)

    # -- fields in particle-id order -------------------------------------------------
    def engine_field(self, name: str) -> np.ndarray:
        """A per-particle field in the engine's current (cell-sorted) order: row k is
        particle ``self.ids[k]``.  The engine's own array where there is one (not a copy)."""
        S, K = self.S, self.K
        src = {
            "position": S.x, "velocity": S.v, "density": S.rho, "mass": S.m, "acceleration": S.a,
            "pressure": K.p, "sound_speed": K.c, "neighbours": K.nnb,
        }
        if self.spec.energy:
            src["internal_energy"] = S.E
        if self.spec.carries("al"):
            src["viscosity_alpha"] = S.al
        if name == "temperature" and self.spec.buoyancy:
            return S.E / self.cfg.material.cv if self.spec.energy else S.T
        return src[name]

    def field(self, name: str) -> np.ndarray:
        """A per-particle field in the original particle order."""
        data = self.engine_field(name)
        out = np.empty_like(data)
        out[self.S.ids] = data
        return out

    @property
    def ids(self) -> np.ndarray:
        return self.S.ids

    def checkpoint(self) -> tuple[dict[str, np.ndarray], dict]:
        """The complete engine state (sorted order) and the step/time counters."""
        arrays = dict(self.S._asdict())
        for name in self._carried():  # scratch the next step reads (transport, shifting)
            arrays[name] = getattr(self.K, name)
        arrays["xref"] = self.xref  # the neighbour list is rebuilt from it exactly
        cnt = self.counters
        return arrays, {"time": float(cnt[L.C_TIME]), "dt_next": float(cnt[L.C_DT_NEXT]),
                        "limit_next": float(cnt[L.C_LIMIT_NEXT]), "step": int(self.step)}

    def _carried(self) -> list[str]:
        """The scratch arrays computed at the end of a step and read by the next
        (terms.Array.carried): checkpointed with the state."""
        return [a.name for a in self.spec.arrays() if a.carried]

    def restore(self, arrays: dict[str, np.ndarray], attrs: dict) -> None:
        """Continue from a checkpoint taken by :meth:`checkpoint` (after initialize)."""
        for name, arr in self.S._asdict().items():
            if arr.size == 0 and name not in arrays:  # a term this run does not use (older files lack it)
                continue
            src = arrays[name]
            if src.shape != arr.shape or src.dtype != arr.dtype:
                raise ValueError(f"checkpoint array {name} has shape {src.shape}, expected {arr.shape}")
            arr[...] = src
        for name in self._carried():
            getattr(self.K, name)[...] = arrays[name]
        xref = arrays.get("xref")
        self.xref[...] = xref if xref is not None and xref.shape == self.xref.shape else self.S.x
        self.counters[[L.C_TIME, L.C_DT_NEXT, L.C_LIMIT_NEXT]] = (attrs["time"], attrs["dt_next"],
                                                                   attrs["limit_next"])
        self.step = int(attrs["step"])
        self.initialized = True
        self.relist = True  # the list of the checkpointed run, rebuilt from xref by the next advance

    def frame(self) -> dict[str, np.ndarray]:
        """The output fields of the current state, in particle-id order."""
        return {name: self.field(name) for name in self.frame_fields()}

    def nbytes_per_particle(self) -> float:
        """Bytes of per-particle arrays actually allocated, divided by N."""
        K = self.K
        per = [*self.S, *self.B, *(a for name, a in K._asdict().items() if name != "part"), self.G.order,
               self.ns[:2 * self.n], self.xref, self.nb]
        return sum(a.nbytes for a in per) / self.n

    def frame_fields(self) -> list[str]:
        names = ["position", "velocity", "density", "pressure"]
        if self.spec.energy:
            names.append("internal_energy")
        if self.spec.buoyancy:
            names.append("temperature")
        if self.spec.carries("al"):
            names.append("viscosity_alpha")
        return names
