"""The registry of the engine's terms: every switch, parameter and array declared once.

A *switch* selects what a variant of the engine computes (a field of
:class:`EngineSpec`).  A compile-time switch becomes a module constant of the
generated engine, named ``switch.name.upper()`` (a tuple switch one constant
per axis, ``NAME_X``, ``NAME_Y``, ``NAME_Z``), so numba folds a disabled term
out of the machine code.  A runtime switch (``runtime=True``) only describes
the scene: its term always runs, at a neutral value where the scene does not
use it (gravity 0, no pushes), so it does not multiply the variants.

A *term* is one piece of physics or numerics: its title, equation, formula and
reference (listed by ``sphrun explain`` and written into every output file),
the parameters it reads and the per-particle arrays it needs.  It is active
where ``active(spec)`` says, usually where its own switch is on.

A *parameter* is a float the compiled code reads from the immutable
:data:`Params` tuple, filled by :func:`pack_params` from the scene's config
keys (``key``), from inputs the front end computes (``"@name"``) or from other
parameters (``derive``).

Adding a term: a :class:`Term` entry here (with its switch and parameters),
its pair function in :mod:`sphrun.engine.pairs`, one call under its switch in
:mod:`sphrun.engine.body`, and its config model in :mod:`sphrun.config`.
:class:`EngineSpec`, the generated header, ``explain``, the fields and bytes
per particle and the parameter packing follow from this module.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import asdict, dataclass, field, make_dataclass
from typing import Any, Callable, Optional

from .codes import CHECK_KEYS
from .eos import IDEAL_GAS, TAIT
from .kernels import (CUBIC_SPLINE, KERNELS, QUINTIC_SPLINE, SUPPORT, WENDLAND_C2, WENDLAND_C4, WENDLAND_C6,
                      kernel_shape, sigma)

# density diffusion (delta-SPH) kinds, the values of the density_diffusion switch
DIFFUSION_NONE = 0
DIFFUSION_MOLTENI = 1
DIFFUSION_ANTUONO = 2
DIFFUSION_FOURTAKAS = 3
DIFFUSION_KINDS = {"molteni": DIFFUSION_MOLTENI, "antuono": DIFFUSION_ANTUONO, "fourtakas": DIFFUSION_FOURTAKAS}
# artificial conductivity's signal velocity, the values of the conductivity switch
CONDUCTIVITY_NONE = 0
CONDUCTIVITY_PRESSURE = 1
CONDUCTIVITY_VELOCITY = 2
CONDUCTIVITY_SOUND = 3
CONDUCTIVITY_SIGNALS = {"pressure": CONDUCTIVITY_PRESSURE, "velocity": CONDUCTIVITY_VELOCITY,
                        "sound": CONDUCTIVITY_SOUND}
_SIGNAL_TEXT = {CONDUCTIVITY_PRESSURE: ("Price 2008", "sqrt(|p_i - p_j| / rhobar_ij)"),
                CONDUCTIVITY_VELOCITY: ("Wadsley et al. 2008 signal", "|u_ij . r^_ij|"),
                CONDUCTIVITY_SOUND: ("sound-speed signal (Noh 1987)", "(c_i + c_j) / 2")}
# artificial-viscosity switch kinds, the values of the av_switch switch
AV_SWITCH_NONE = 0
AV_SWITCH_MM = 1
AV_SWITCH_CD = 2
AV_SWITCH_KINDS = {"morris_monaghan": AV_SWITCH_MM, "cullen_dehnen": AV_SWITCH_CD}


def _present(value) -> bool:
    """A term switched on by an optional config model or a non-empty list."""
    return value is not None and value != []


@dataclass(frozen=True)
class Switch:
    """One field of :class:`EngineSpec`: where its value comes from and what it compiles to.

    ``of`` turns the value at config key ``key`` into the switch value (where
    the key is absent or None, ``default``; an optional model's switch is off).
    """

    name: str
    key: str
    default: Any = False
    of: Callable[[Any], Any] = bool
    runtime: bool = False
    doc: str = ""


@dataclass(frozen=True)
class Param:
    """One float of :data:`Params`.

    The value is ``of(config value at key)`` (``"@name"``: an input of the
    front end; ``index``: one component of a vector), ``default`` where the key
    is absent or None (a callable default takes the parameters so far), or
    ``derive(values)`` from the parameters declared before it.  ``lo``/``hi``
    are the bounds the compiled code relies on (inclusive unless ``open``).
    """

    name: str
    doc: str
    key: Optional[str] = None
    index: Optional[int] = None
    of: Optional[Callable[[Any], float]] = None
    default: Any = 0.0
    derive: Optional[Callable[[dict], float]] = None
    lo: Optional[float] = None
    hi: Optional[float] = None
    open: bool = False
    unit: str = ""


@dataclass(frozen=True)
class Term:
    """One term of the engine: what it computes, from which switch, with what."""

    name: str
    title: Callable[[Any], str] | str      # each of these three: text, or a function of the spec
    equation: Callable[[Any], str] | str
    formula: Callable[[Any], str] | str
    reference: str = ""
    switch: Optional[Switch] = None
    active: Optional[Callable[[Any], bool]] = None
    params: tuple[Param, ...] = ()
    arrays: tuple[str, ...] | Callable[[Any], tuple[str, ...]] = ()  # names in ARRAYS (or a function of the spec)

    def is_active(self, spec) -> bool:
        if self.active is not None:
            return bool(self.active(spec))
        if self.switch is not None:
            return bool(getattr(spec, self.switch.name))
        return True

    def needs(self, spec) -> tuple[str, ...]:
        """The names of the per-particle arrays this term needs in a spec."""
        return self.arrays(spec) if callable(self.arrays) else self.arrays

    def describe(self, spec) -> tuple[str, str, str]:
        """(title, equation, formula) for a spec."""
        return tuple(v(spec) if callable(v) else v for v in (self.title, self.equation, self.formula))


@dataclass(frozen=True)
class Array:
    """A per-particle array: its container (state arrays are double-buffered for
    the reorder), components (1, "D" or a number), type, and the label
    ``explain`` lists it under (None: not listed)."""

    name: str
    group: str            # "state", "scratch" or "list"
    comps: Any = 1        # 1, "D" or an int
    dtype: str = "real"   # "real" (float64 or float32), "int64", "int32"
    label: Optional[str] = None
    always: bool = False  # carried by every variant (otherwise only where an active term names it)
    carried: bool = False  # scratch computed at the end of a step and read by the next one: checkpointed

    def nbytes(self, spec) -> int:
        size = {"real": 4 if spec.float32 else 8, "int64": 8, "int32": 4}[self.dtype]
        comps = spec.dim if self.comps == "D" else self.comps
        return comps * size * (2 if self.group == "state" else 1)


# ------------------------------------------------------------------ arrays
#: every per-particle array, in the order ``explain`` lists the labelled ones
ARRAYS = (
    Array("x", "state", "D", label="position", always=True),
    Array("v", "state", "D", label="velocity", always=True),
    Array("a", "state", "D", label="acceleration", always=True),
    Array("rho", "state", label="density", always=True),
    Array("m", "state", label="mass", always=True),
    Array("p", "scratch", label="pressure", always=True),
    Array("c", "scratch", label="sound_speed", always=True),
    Array("drho", "state", label="density rate"),
    Array("E", "state", label="internal_energy"),
    Array("dE", "state", label="internal_energy rate"),
    Array("T", "state", label="temperature"),
    Array("al", "state", label="artificial-viscosity alpha"),
    Array("dal", "state", label="alpha rate (Cullen & Dehnen switch: the last div u)"),
    Array("xo", "scratch", "D", label="position before the drift (walls)"),
    Array("vp", "scratch", "D", label="predicted velocity"),
    Array("ab", "scratch", "D", label="transport-velocity acceleration", carried=True),
    Array("gr", "scratch", "D", label="renormalised density gradient (delta-SPH)"),
    Array("ds", "scratch", "D", label="shifting velocity", carried=True),
    Array("bn", "scratch", "D", label="boundary-particle normal"),
    Array("inwall", "scratch", dtype="int32", label="fluid particle inside a wall (check)"),
    Array("ids", "state", dtype="int64", always=True),
    Array("cell", "state", dtype="int64", always=True),
    Array("rhop", "scratch", always=True),
    Array("pr", "scratch", always=True),
    Array("nnb", "scratch", dtype="int32", always=True),
    Array("order", "scratch", dtype="int64", always=True),   # the grid's sort order
    Array("Ep", "scratch"),
    Array("hk", "scratch", 4),
    Array("om", "scratch", label="grad-h correction Omega"),
    Array("ze", "scratch", label="pressure-energy grad-h coefficient"),
    Array("dc", "scratch", 2, label="velocity divergence and curl (Cullen & Dehnen switch)"),
    Array("xref", "list", "D", always=True),                 # positions of the list's build
    Array("ns", "list", 2, dtype="int64", always=True),      # list starts and ends
)
ARRAY = {a.name: a for a in ARRAYS}

# ---------------------------------------------------------------- switches
DIM = Switch("dim", "dimension", 3, int, doc="dimension D")
SUMMATION = Switch("summation", "physics.density", of=lambda v: v == "summation",
                   doc="density by summation (else the continuity equation)")
ENERGY = Switch("energy", "physics.energy_equation", doc="thermal energy equation")
EOS = Switch("eos", "material.eos.kind", TAIT, lambda v: IDEAL_GAS if v == "ideal_gas" else TAIT,
             doc="equation of state (IDEAL_GAS or TAIT)")
AV = Switch("av", "physics.artificial_viscosity", of=_present, doc="Monaghan artificial viscosity")
AV_SWITCH = Switch("av_switch", "physics.artificial_viscosity.switch.kind", AV_SWITCH_NONE,
                   lambda v: AV_SWITCH_KINDS.get(v, AV_SWITCH_NONE),
                   doc="per-particle artificial-viscosity alpha: 0 off, 1 Morris & Monaghan 1997, "
                       "2 Cullen & Dehnen 2010")
CONDUCTIVITY = Switch("conductivity", "physics.artificial_conductivity.signal", CONDUCTIVITY_NONE,
                      lambda v: CONDUCTIVITY_SIGNALS.get(v, CONDUCTIVITY_NONE),
                      doc="artificial conductivity's signal velocity (0: off)")
ENERGY_ASYMMETRIC = Switch("energy_asymmetric", "physics.energy_form", of=lambda v: v == "asymmetric",
                           doc="energy equation from the particle's own pressure (else eq. 16's average)")
VISC = Switch("visc", "physics.viscosity", of=_present, doc="physical viscosity")
DIFFUSION = Switch("density_diffusion", "physics.density_diffusion.kind", DIFFUSION_NONE,
                   lambda v: DIFFUSION_KINDS.get(v, DIFFUSION_NONE), doc="density diffusion kind (delta-SPH)")
GRAVITY = Switch("gravity", "physics.gravity", of=_present, runtime=True, doc="gravity (g = 0 where off)")
BUOYANCY = Switch("buoyancy", "physics.buoyancy", of=_present, doc="buoyancy")
EXTERNAL = Switch("external", "physics.external_forces", of=_present, runtime=True,
                  doc="scripted pushes (a loop over none where off)")
WALLS = Switch("walls", "boundaries", of=_present, runtime=True,
               doc="wall collisions (a runtime switch: the engine tests the pre-drift positions, carried only with walls)")
ADAPTIVE_H = Switch("adaptive_h", "kernel.adaptive", doc="adaptive smoothing lengths")
GRAD_H = Switch("grad_h", "kernel.grad_h", doc="smoothing lengths solved with the density, grad-h terms")
PRESSURE_ENERGY = Switch("pressure_energy", "physics.formulation", of=lambda v: v == "pressure_energy",
                         doc="pressure summed from the neighbours' energies (else from the density)")
BOUNDARY_PARTICLES = Switch("boundary_particles", "particles.blocks", of=lambda blocks: any(b.boundary for b in blocks),
                            doc="fixed boundary particles")
SHIFTING = Switch("shifting", "physics.shifting", of=_present, doc="particle shifting")
FREE_SLIP = Switch("free_slip", "physics.wall_slip", of=lambda v: v == "free_slip",
                   doc="free-slip boundary particles (no viscous term between fluid and wall)")
MIRROR = Switch("mirror", "boundaries", of=lambda bs: any(getattr(b, "mirror", False) for b in (bs or [])),
                doc="mirror walls: particles near them see their neighbours' and their own images")
TRANSPORT = Switch("transport", "physics.transport_velocity", of=_present, doc="transport velocity")
PERIODIC = Switch("periodic", "domain.periodic", (False, False, False),
                  lambda v: tuple(bool(f) for f in (list(v or []) + [False] * 3)[:3]), doc="periodic axes")
KERNEL = Switch("kernel", "kernel.kind", CUBIC_SPLINE, lambda v: KERNELS[v], doc="smoothing kernel")
FLOAT32 = Switch("float32", "run.precision", of=lambda v: v == "float32",
                 doc="float32 particle arrays, and float32 arithmetic in the pair loops (sphrun.engine.build.real32_source)")


def _kernel_title(s) -> str:
    return "kernel: " + {CUBIC_SPLINE: "cubic B-spline", WENDLAND_C2: "Wendland C2", QUINTIC_SPLINE: "quintic spline",
                         WENDLAND_C4: "Wendland C4", WENDLAND_C6: "Wendland C6"}[s.kernel]


def _kernel_formula(s) -> str:
    if s.kernel == CUBIC_SPLINE:
        return f"W = sigma/h^{s.dim} {{1 - 3/2 s^2 + 3/4 s^3 | 1/4 (2 - s)^3}}, s = r/h, support 2h"
    if s.kernel == QUINTIC_SPLINE:
        return (f"W = sigma/h^{s.dim} ((3 - s)^5 - 6 (2 - s)^5 + 15 (1 - s)^5), each term where positive, "
                "s = 3r/(2h), support 2h")
    shape = {WENDLAND_C2: ("t^3 (3/2 q + 1)", "t^4 (2 q + 1)"),
             WENDLAND_C4: ("t^5 (1 + 5u + 8u^2)", "t^6 (1 + 6u + 35/3 u^2)"),
             WENDLAND_C6: ("t^7 (1 + 7u + 19u^2 + 21u^3)", "t^8 (1 + 8u + 25u^2 + 32u^3)")}[s.kernel]
    return f"W = sigma/h^{s.dim} " + shape[0 if s.dim == 1 else 1] + ", u = q/2, t = 1 - u, q = r/h, support 2h"


def _diffusion_title(s) -> str:
    kind = {DIFFUSION_MOLTENI: "Molteni & Colagrossi 2009", DIFFUSION_ANTUONO: "Antuono et al. 2010",
            DIFFUSION_FOURTAKAS: "Fourtakas et al. 2019"}.get(s.density_diffusion, "")
    return "density diffusion: " + kind


def _diffusion_equation(s) -> str:
    return {DIFFUSION_MOLTENI: "their eq. 9", DIFFUSION_ANTUONO: "Antuono et al. 2010, eq. 5",
            DIFFUSION_FOURTAKAS: "their eq. 14"}.get(s.density_diffusion, "")


def _diffusion_formula(s) -> str:
    core = "drho_i/dt += 2 delta h c0 sum_j (rho_i - rho_j{}) (-grad_i W_ij . r_ij)/(r^2 + eta^2) m_j/rho_j"
    return core.format({DIFFUSION_MOLTENI: "", DIFFUSION_ANTUONO: " - (<grad rho>_i + <grad rho>_j)/2 . r_ij",
                        DIFFUSION_FOURTAKAS: " - rho^H_ij"}.get(s.density_diffusion, "")) + {
        DIFFUSION_MOLTENI: "",
        DIFFUSION_ANTUONO: ", <grad rho>_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j, "
                           "L_i = (sum_j r_ji (x) grad_i W_ij V_j)^-1",
        DIFFUSION_FOURTAKAS: ", rho^H_ij = rho0 ((1 + rho0 g . r_ij / p0)^(1/gamma) - 1)",
    }.get(s.density_diffusion, "") + "; between fluid particles"


_PAIR_ALPHA = "Pi_ij with alpha_ij = (alpha_i + alpha_j)/2, beta_ij = beta alpha_ij / alpha"
#: per switch kind: (equation, formula, reference)
_SWITCH_TEXT = {
    AV_SWITCH_NONE: ("", "", ""),
    AV_SWITCH_MM: (
        "Morris & Monaghan 1997",
        "d alpha_i/dt = -(alpha_i - alpha_min) / tau_i + max(-div u_i, 0) (alpha - alpha_i), "
        "tau_i = h_i / (C c_i), div u_i = -1/rho_i sum_j m_j u_ij . grad_i W_ij; " + _PAIR_ALPHA,
        "Morris & Monaghan 1997, J. Comput. Phys. 136; Rosswog, Davies, Thielemann & Piran 2000, "
        "Astron. Astrophys. 360 (the source's factor alpha - alpha_i)"),
    AV_SWITCH_CD: (
        "Cullen & Dehnen 2010",
        "A_i = xi_i max(-d(div u_i)/dt, 0), d(div u)/dt from the last two steps; "
        "xi_i = (div u_i)^2 / ((div u_i)^2 + |curl u_i|^2 + 1e-4 c_i^2/h_i^2); "
        "alpha_loc = alpha h_i^2 A_i / (h_i^2 A_i + c_i^2); alpha_i -> alpha_loc where alpha_loc > alpha_i, "
        "else alpha_loc + (alpha_i - alpha_loc) exp(-dt / tau_i), tau_i = h_i / (C c_i), at least alpha_min; "
        "div u_i = -1/rho_i sum_j m_j u_ij . grad_i W_ij, curl u_i = -1/rho_i sum_j m_j u_ij x grad_i W_ij; "
        + _PAIR_ALPHA,
        "Cullen & Dehnen 2010, Mon. Not. R. Astron. Soc. 408; d(div u)/dt by the difference of two steps as in "
        "Borrow et al. 2022, Mon. Not. R. Astron. Soc. 511 (SPHENIX), with a shear limiter from the curl "
        "(Balsara 1995, J. Comput. Phys. 121) in place of the traceless shear tensor"),
}


def _switch_title(s) -> str:
    return "artificial viscosity: " + {AV_SWITCH_MM: "Morris & Monaghan switch",
                                       AV_SWITCH_CD: "Cullen & Dehnen switch"}.get(s.av_switch, "switch")


def _surface_default(dim: int) -> float:
    """Free-surface threshold of the divergence of the position (D inside the fluid):
    DualSPHysics' 1.5 in 2D and 2.75 in 3D, and 0.75 D in 1D."""
    return {1: 0.75, 2: 1.5, 3: 2.75}[dim]


def _skin(v: dict) -> float:
    return v["neighbour_skin"] * SUPPORT * v["h_max"]


# ------------------------------------------------------------------- terms
#: every term, in the order ``explain`` and output files list them
TERMS = (
    Term("dimension", "dimension", "-", "", switch=DIM, active=lambda s: False),
    Term("kernel", _kernel_title, lambda s: {CUBIC_SPLINE: "eqs. 3-4", QUINTIC_SPLINE: "Morris 1996"}.get(
        s.kernel, "Dehnen & Aly 2012"), _kernel_formula,
         "Monaghan & Lattanzio 1985 (cubic spline); Morris 1996, J. Comput. Phys. 127 (quintic spline); "
         "Wendland 1995, Dehnen & Aly 2012, Mon. Not. R. Astron. Soc. 425 (Wendland C2, C4, C6)",
         switch=KERNEL, active=lambda s: True, params=(
             Param("hdx", "h in units of the spacing", "kernel.hdx", lo=0.5, hi=4.0, open=True),
             Param("dx", "particle spacing (the paper's CFL number)", "particles.spacing", lo=0.0, open=True,
                   unit="m"),
             Param("h", "smoothing length h = hdx dx", derive=lambda v: v["hdx"] * v["dx"], unit="m"),
             Param("h_max", "largest smoothing length (adaptive h: its cap; the grid is built for it)",
                   "@h_max", unit="m"),
             Param("support2", "(2h)^2 (adaptive h: (2 h_max)^2)",
                   derive=lambda v: (SUPPORT * (v["h_max"] if v["adaptive_h"] else v["h"])) ** 2),
             Param("wnorm", "sigma / h^D", derive=lambda v: sigma(v["dim"], v["kernel"]) / v["h"] ** v["dim"]),
             Param("gnorm", "sigma / h^(D+1)",
                   derive=lambda v: sigma(v["dim"], v["kernel"]) / v["h"] ** (v["dim"] + 1)),
             Param("sigma", "kernel normalisation sigma_D", derive=lambda v: sigma(v["dim"], v["kernel"])),
         )),
    Term("summation", "density: summation", "eq. 2", "rho_i = sum_j m_j W_ij", switch=SUMMATION),
    Term("continuity", "density: continuity", "eq. 15", "drho_i/dt = sum_j m_j u_ij . grad_i W_ij",
         active=lambda s: not s.summation, arrays=("drho", "vp")),
    Term("eos", lambda s: "eos: ideal gas" if s.eos == IDEAL_GAS else "eos: Tait stiff gas",
         lambda s: "eqs. 10, 18" if s.eos == IDEAL_GAS else "eq. 11",
         lambda s: "p = (gamma - 1) rho E, c = sqrt(gamma p / rho)" if s.eos == IDEAL_GAS else
         "p = p0 ((rho/rho0)^gamma - 1), p0 = rho0 c0^2/gamma, c^2 = c0^2 (rho/rho0)^(gamma-1)",
         "Monaghan 1994 (Tait)", switch=EOS, active=lambda s: True, params=(
             Param("rho0", "reference density", "material.rho0", lo=0.0, hi=1e9, open=True, unit="kg/m^3"),
             Param("gamma", "adiabatic index / Tait exponent", "material.eos.gamma", lo=1.0),
             Param("c0", "Tait reference sound speed", "material.eos.c0", lo=0.0, hi=3e8, open=True, unit="m/s"),
             Param("p0", "Tait reference pressure rho0 c0^2 / gamma",
                   derive=lambda v: v["rho0"] * v["c0"] ** 2 / v["gamma"] if v["eos"] == TAIT else 0.0,
                   unit="Pa"),
             Param("cv", "specific heat at constant volume (T = E / cv)", "material.cv", lo=0.0, open=True,
                   unit="J/(kg K)"),
         )),
    Term("momentum", "momentum: pressure gradient", "eqs. 13-14",
         lambda s: "du_i/dt = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2" + (" + Pi_ij" if s.av else "")
         + ") grad_i W_ij"),
    Term("artificial_viscosity", "artificial viscosity: Monaghan", "eq. 17",
         "Pi_ij = (-alpha cbar mu_ij + beta mu_ij^2)/rhobar, mu_ij = h u_ij.r_ij/(r^2 + eta^2), u_ij.r_ij < 0",
         "Monaghan 1992, Annu. Rev. Astron. Astrophys. 30", switch=AV, arrays=("vp",), params=(
             Param("alpha", "linear coefficient", "physics.artificial_viscosity.alpha", lo=0.0),
             Param("beta", "quadratic coefficient", "physics.artificial_viscosity.beta", lo=0.0),
             Param("eta", "eta / h in mu_ij (also the regulariser of the other pair terms)",
                   "physics.artificial_viscosity.eta", default=0.1, lo=0.0, hi=1.0, open=True),
             Param("eta2", "(eta h)^2", derive=lambda v: (v["eta"] * v["h"]) ** 2),
         )),
    Term("energy", lambda s: "thermal energy equation" + (": asymmetric" if s.energy_asymmetric else ""),
         lambda s: "Monaghan 1992" if s.energy_asymmetric else "eq. 16",
         lambda s: ("dE_i/dt = sum_j m_j (p_i/rho_i^2 + Pi_ij/2) u_ij . grad_i W_ij" if s.energy_asymmetric else
                    "dE_i/dt = 1/2 sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2 + Pi_ij) u_ij . grad_i W_ij"),
         "Monaghan 1992, Annu. Rev. Astron. Astrophys. 30 (asymmetric form)",
         switch=ENERGY, arrays=("E", "dE", "Ep", "vp")),
    Term("energy_form", "energy equation's form", "-", "", switch=ENERGY_ASYMMETRIC, active=lambda s: False),
    Term("viscosity_switch", _switch_title, lambda s: _SWITCH_TEXT[s.av_switch][0],
         lambda s: _SWITCH_TEXT[s.av_switch][1], lambda s: _SWITCH_TEXT[s.av_switch][2], switch=AV_SWITCH,
         active=lambda s: s.av and s.av_switch != AV_SWITCH_NONE,
         arrays=lambda s: ("al", "dal", "dc") if s.av_switch == AV_SWITCH_CD else ("al", "dal"), params=(
             Param("alpha_min", "floor of the per-particle alpha", "physics.artificial_viscosity.switch.alpha_min",
                   default=0.1, lo=0.0),
             Param("av_decay", "C of the decay time h / (C c)", "physics.artificial_viscosity.switch.decay",
                   default=0.1, lo=0.0, hi=1.0, open=True),
             Param("beta_per_alpha", "beta / alpha, the quadratic term's share",
                   derive=lambda v: v["beta"] / v["alpha"] if v["alpha"] > 0.0 else 0.0),
         )),
    Term("conductivity", lambda s: "artificial conductivity: " + _SIGNAL_TEXT[s.conductivity][0],
         "Price 2008",
         lambda s: "dE_i/dt += sum_j m_j alpha_u v_sig (E_i - E_j) / rhobar_ij r^_ij . grad_i W_ij, v_sig = "
         + _SIGNAL_TEXT[s.conductivity][1],
         "Price 2008, J. Comput. Phys. 227; Wadsley, Veeravalli & Couchman 2008, Mon. Not. R. Astron. Soc. 387 "
         "(velocity signal); Noh 1987, J. Comput. Phys. 72 and Sigalotti et al. 2006, J. Comput. Phys. 212 "
         "(sound signal)", switch=CONDUCTIVITY, active=lambda s: s.energy and s.conductivity != CONDUCTIVITY_NONE,
         params=(
             Param("alpha_u", "alpha_u, the conductivity's coefficient", "physics.artificial_conductivity.alpha_u",
                   default=1.0, lo=0.0, hi=10.0, open=True),
         )),
    Term("viscosity", "viscosity: Morris et al. 1997", "eq. 19",
         "du_i/dt += sum_j m_j (mu_i + mu_j)/(rho_i rho_j) r_ij.grad_i W_ij/(r^2 + eta^2) u_ij",
         "Morris, Fox & Zhu 1997, J. Comput. Phys. 136", switch=VISC, arrays=("vp",), params=(
             Param("nu", "kinematic viscosity", "physics.viscosity.nu", lo=0.0, unit="m^2/s"),
         )),
    Term("density_diffusion", _diffusion_title, _diffusion_equation, _diffusion_formula,
         "Molteni & Colagrossi 2009, Comput. Phys. Commun. 180; Antuono et al. 2010, Comput. Phys. Commun. 181 "
         "and Marrone et al. 2011, Comput. Methods Appl. Mech. Engrg. 200 (antuono); Fourtakas et al. 2019, "
         "Comput. Fluids 190 (fourtakas)", switch=DIFFUSION,
         arrays=lambda s: ("gr",) if s.density_diffusion == DIFFUSION_ANTUONO else (), params=(
             Param("delta", "delta-SPH coefficient", "physics.density_diffusion.delta", lo=0.0, hi=1.0),
             Param("diffusion", "delta h c0, the diffusion coefficient of the density",
                   derive=lambda v: v["delta"] * v["h"] * v["c0"], unit="m^2/s"),
             Param("hydro_k", "rho0 / p0, for the hydrostatic density difference (fourtakas)",
                   derive=lambda v: v["rho0"] / v["p0"] if v["p0"] > 0.0 else 0.0, unit="s^2/m^2"),
         )),
    Term("shifting", "particle shifting: Lind et al. 2012", "Skillen et al. 2013, eq. 8",
         "x_i += dt s_i, s_i = -A h |u_i| sum_j [1 + R (W_ij/W(dx))^n] grad_i W_ij m_j/rho0; "
         "only the part along the surface where -sum_j r_ij . grad_i W_ij m_j/rho0 < threshold; "
         "du_i/dt += (s_i . grad) u_i, drho_i/dt += s_i . grad rho_i (Taylor correction)",
         "Lind, Xu, Stansby & Rogers 2012, J. Comput. Phys. 231; Skillen et al. 2013, Comput. Methods Appl. "
         "Mech. Engrg. 265; Monaghan 2000, J. Comput. Phys. 159 (tensile term)", switch=SHIFTING,
         arrays=("ds", "vp"), params=(
             Param("shift_a", "A, the shifting coefficient", "physics.shifting.coefficient", lo=0.0, hi=100.0,
                   open=True),
             Param("shift_r", "R, the tensile-term coefficient", "physics.shifting.tensile", lo=0.0, hi=1.0),
             Param("shift_n", "n, the tensile-term exponent", "physics.shifting.exponent", default=4.0, lo=1.0,
                   hi=8.0),
             Param("shift_surface", "free-surface threshold on the divergence of the position",
                   "physics.shifting.surface", default=lambda v: _surface_default(v["dim"]), lo=0.0, open=True),
             Param("w_dx_inv", "1 / W(dx), the tensile term's reference",
                   derive=lambda v: 1.0 / (v["wnorm"] * kernel_shape(1.0 / v["hdx"], v["dim"], v["kernel"]))),
         )),
    Term("gravity", "gravity", "eq. 7", "du_i/dt += g", switch=GRAVITY, params=(
        Param("g_x", "gravity, x", "physics.gravity", index=0, unit="m/s^2"),
        Param("g_y", "gravity, y", "physics.gravity", index=1, unit="m/s^2"),
        Param("g_z", "gravity, z", "physics.gravity", index=2, unit="m/s^2"),
    )),
    Term("buoyancy", "buoyancy: Foster and Metaxas 1997", "eq. 20",
         lambda s: "du_i/dt += -beta (T_i - T0) g, T = " + ("E / cv" if s.energy else "per-particle T"),
         "Foster & Metaxas 1997, Graph. Models Image Process. 58", switch=BUOYANCY,
         arrays=lambda s: () if s.energy else ("T",), params=(  # with the energy equation T = E / cv
             Param("buoy_beta", "thermal expansion coefficient", "physics.buoyancy.beta", lo=0.0, unit="1/K"),
             Param("T0", "reference temperature", "physics.buoyancy.T0", lo=0.0, open=True, unit="K"),
         )),
    Term("external", "scripted pushes", "eq. 14 (F)", "du_i/dt += a_k inside box k during [t0_k, t1_k]",
         switch=EXTERNAL),
    Term("walls", "boundaries: point/plane collision", "section IV-D",
         "d = (P - X).n < 0: P -= (1 + e) d n, V_N -> -e V_N, V_T -> (1 - f) V_T", "Witkin 1993",
         switch=WALLS, arrays=("xo",)),
    Term("adaptive_h", "adaptive smoothing length", "Monaghan 1992; Price 2012",
         "h_i = hdx (m_i/rho_i)^(1/D) from the last step's density; W_ij = (W(h_i) + W(h_j))/2",
         "Price 2012, J. Comput. Phys. 231", switch=ADAPTIVE_H, active=lambda s: s.adaptive_h and not s.grad_h,
         arrays=("hk",)),
    Term("grad_h", "smoothing length from the density, grad-h terms", "Springel & Hernquist 2002",
         "rho_i = sum_j m_j W(r_ij, h_i) = m_i (hdx / h_i)^D solved for h_i (Newton-Raphson, |dh|/h < 1e-6); "
         "Omega_i = 1 + h_i / (D rho_i) sum_j m_j dW(h_i)/dh; "
         "du_i/dt = -sum_j m_j (p_i/(Omega_i rho_i^2) grad W(h_i) + p_j/(Omega_j rho_j^2) grad W(h_j) "
         "+ Pi_ij (grad W(h_i) + grad W(h_j))/2); dE_i/dt from the same p/(Omega rho^2) terms",
         "Springel & Hernquist 2002, Mon. Not. R. Astron. Soc. 333; Monaghan 2002; Price 2012, J. Comput. Phys. 231",
         switch=GRAD_H, active=lambda s: s.adaptive_h and s.grad_h, arrays=("hk", "om")),
    Term("pressure_energy", "pressure-energy formulation",
         lambda s: "Hopkins 2013" if s.adaptive_h and s.grad_h else "Saitoh & Makino 2013",
         "P_i = (gamma - 1) sum_j m_j E_j W_ij (the density's W_ij); "
         "du_i/dt = -sum_j m_j ((gamma-1)^2 E_i E_j) (f_ij/P_i + f_ji/P_j) grad W_ij - sum_j m_j Pi_ij grad W_ij, "
         "f_ij = 1; dE_i/dt from the same terms (the energy form as set); with grad_h: W(r_ij, h_i) in P_i, "
         "f_ij/P_i grad W(h_i) + f_ji/P_j grad W(h_j), f_ij = 1 - m_i h_i dP_i/dh / ((gamma - 1) m_j E_j D rho_i "
         "Omega_i); "
         "across a contact in pressure equilibrium the summed pressure is even: no blip from the density's smoothing",
         "Saitoh & Makino 2013, Astrophys. J. 768, 44 (density-independent SPH); Hopkins 2013, Mon. Not. R. "
         "Astron. Soc. 428, 2840 (the form with grad-h terms)", switch=PRESSURE_ENERGY,
         arrays=lambda s: ("ze",) if s.adaptive_h and s.grad_h else ()),
    Term("boundary_particles", "boundary particles: Adami, Hu & Adams 2012", "their eq. 27",
         "fixed; p_w = (sum_f p_f W_wf + g . sum_f rho_f r_wf W_wf) / sum_f W_wf, u_w = 0; "
         "normal n_w along -sum_b grad_w W_wb V_b; a fluid particle within dx of w and behind its normal "
         "is inside the wall (check)",
         "Adami, Hu & Adams 2012, J. Comput. Phys. 231", switch=BOUNDARY_PARTICLES, arrays=("bn", "inwall"),
         params=(
             Param("n_fluid", "particles with ids >= this are boundary particles", "@n_fluid"),
         )),
    Term("free_slip", "boundary particles: free slip", "-",
         "no physical viscosity between fluid and boundary particles; the artificial viscosity sees the "
         "normal approach only, u_ij . r_ij -> (u_i . n_w)(r_ij . n_w); p_w = max(p_w, 0): a wall pushes "
         "the fluid and never pulls it",
         "Adami, Hu & Adams 2012, J. Comput. Phys. 231 (section 2.3)", switch=FREE_SLIP),
    Term("mirror", "mirror walls (ghost particles)", "-",
         "for particle i with 0 <= d_i = (x_i - q).n < reach of a mirror plane (q, n), every neighbour j "
         "and i itself also act through the image j': x_j' = x_j - 2 ((x_j - q).n) n, u_j' = u_j - 2 (u_j.n) n, "
         "m, rho, p, E, h and alpha of j; in the density sum, the momentum and energy equations, the "
         "artificial viscosity, conductivity and the switches; where two or three perpendicular mirror "
         "walls meet, also the images across the corner (the reflections composed); the flow is that of "
         "the scene mirrored across the walls: reflecting, free-slip walls with full kernel support, and "
         "total energy is kept; an ideal gas's images carry the particle's pressure, a Tait fluid's add the "
         "hydrostatic difference p_j' = p_j + rho_j g . (x_j' - x_j), rho_j' = rho0 (p_j'/p0 + 1)^(1/gamma), so a "
         "mirror floor holds a column at rest",
         "Libersky, Petschek, Carney, Hipp & Allahdadi 1993, J. Comput. Phys. 109 (ghost particles); "
         "Colagrossi & Landrini 2003, J. Comput. Phys. 191 (sec. 3.2, the hydrostatic part)", switch=MIRROR),
    Term("transport", "transport velocity: Adami, Hu & Adams 2013", "their eqs. 13-14",
         "x += dt (u + dt/2 a_b), a_b,i = -(p_b/m_i) sum_j (V_i^2 + V_j^2) grad_i W_ij, V = m/rho "
         "(without their artificial-stress term)",
         "Adami, Hu & Adams 2013, J. Comput. Phys. 241", switch=TRANSPORT, arrays=("ab", "vp"), params=(
             Param("pb", "background pressure", "physics.transport_velocity.background_pressure", lo=0.0,
                   open=True, unit="Pa"),
         )),
    Term("periodic", lambda s: "boundaries: periodic along " + ", ".join("xyz"[k] for k in range(s.dim)
                                                                       if s.periodic[k]),
         "nearest image", "r_ij -> r_ij - L round(r_ij / L); x -> lo + (x - lo) mod L after the drift",
         switch=PERIODIC, active=lambda s: any(s.periodic), params=(
             Param("period_x", "period (domain length) along x", "@length", index=0, unit="m"),
             Param("period_y", "period along y", "@length", index=1, unit="m"),
             Param("period_z", "period along z", "@length", index=2, unit="m"),
         )),
    Term("float32", "precision: float32 particle arrays and pair loops", "-",
         "state and scratch stored as float32; the pair loops and the equation of state computed in float32 "
         "(literals and parameters cast); time, dt, the kicks and drift, the grad-h iteration and the observables' "
         "sums in float64", switch=FLOAT32),
    Term("integrator", "integrator: leap-frog kick-drift-kick", "eqs. 21-22",
         "u += dt/2 a; x += dt u; predict u, rho, E (eq. 22); rates; u += dt/2 a", params=(
             Param("cfl", "Courant number of the convective limit", "time.cfl", lo=0.0, hi=10.0, open=True),
             Param("force_c", "force-limit factor", "time.force_factor", lo=0.0, hi=10.0, open=True),
             Param("visc_c", "viscous-limit factor", "time.viscous_factor", lo=0.0, hi=10.0, open=True),
             Param("dt_fixed", "fixed time step (0: adaptive)", "time.dt", lo=0.0, open=True, unit="s"),
             Param("t_end", "end time", "time.end", lo=0.0, open=True, unit="s"),
             Param("dt_max", "upper bound of the adaptive dt (default end / 10)", "time.dt_max",
                   default=lambda v: v["t_end"] / 10.0, lo=0.0, open=True, unit="s"),
         )),
    Term("neighbour_list", "neighbour list: Verlet", "section IV-E",
         "cells of (1 + skin) 2h / R, list of all j within (1 + skin) 2h, rebuilt once two particles may have "
         "moved a skin (skin 2h) apart: min(|d|_(1) + |d|_(2), diagonal of the displacements' bounding box)",
         "Verlet 1967, Phys. Rev. 159", active=lambda s: False, params=(
             Param("neighbour_skin", "skin as a fraction of the support", "run.neighbour_skin", lo=0.0, hi=1.0),
             Param("skin", "skin (length)", derive=_skin, unit="m"),
             Param("list2", "(support + skin)^2, the list's radius squared",
                   derive=lambda v: (math.sqrt(v["support2"]) + v["skin"]) ** 2),
         )),
    Term("checks", "stability checks", "-", "", active=lambda s: False, params=(
        Param("cfl_max", "bound on the paper's CFL number", "checks.cfl_max", lo=0.0, open=True),
        Param("rho_factor", "density bound factor (0: off)", "checks.density_factor", lo=1.0, open=True),
        Param("e_growth", "bound on the energy growth (0: off)", "checks.energy_growth", lo=0.0, open=True),
        Param("warn", "checks that warn instead of stop, a bit per status code", "checks.warn",
              of=lambda names: float(sum(1 << CHECK_KEYS[n] for n in names))),
    )),
)
TERM = {t.name: t for t in TERMS}

#: every switch, in the order of the registry: the fields of EngineSpec
SWITCHES = tuple({t.switch.name: t.switch for t in TERMS if t.switch is not None}.values())
#: every parameter: the fields of Params
PARAMS = tuple(p for t in TERMS for p in t.params)

Params = namedtuple("Params", [p.name for p in PARAMS], module=__name__)
Params.__doc__ = "The scene's real parameters, as the compiled engine reads them (see PARAMS)."


class _SpecMethods:
    """Everything an engine variant is derived from its switches."""

    def active(self) -> list[Term]:
        return [t for t in TERMS if t.is_active(self)]

    def terms(self) -> list[tuple[str, str, str]]:
        """(term, paper equation, formula) of every term this variant computes."""
        return [t.describe(self) for t in self.active()]

    def active_terms(self) -> list[str]:
        """Names of the terms this variant computes, for output files and reports."""
        return [f"{name} ({eq})" for name, eq, _ in self.terms()]

    def arrays(self) -> list[Array]:
        """The per-particle arrays this variant allocates (others have length 0)."""
        named = {a for t in self.active() for a in t.needs(self)}
        return [a for a in ARRAYS if a.always or a.name in named]

    def carries(self, name: str) -> bool:
        return any(a.name == name for a in self.arrays())

    def fields(self) -> list[str]:
        """Per-particle arrays this variant carries, by label."""
        return [a.label for a in self.arrays() if a.label is not None]

    def compiled(self) -> dict[str, Any]:
        """The compile-time switches and their values: what selects the machine code."""
        return {s.name: getattr(self, s.name) for s in SWITCHES if not s.runtime}

    def constants(self) -> dict[str, Any]:
        """The module constants of this variant's engine."""
        out = {}
        for name, value in self.compiled().items():
            if isinstance(value, tuple):
                out.update({f"{name.upper()}_{ax}": v for ax, v in zip("XYZ", value)})
            else:
                out[name.upper()] = value
        return out

    def header(self) -> str:
        """The lines that replace the body's switch import in the generated module."""
        lines = [f"# sphrun engine variant {asdict(self)}", "# generated file: do not edit"]
        lines += [f"{k} = {v!r}" for k, v in self.constants().items()]
        return "\n".join(lines) + "\n"


EngineSpec = make_dataclass(
    "EngineSpec", [(s.name, type(s.default), field(default=s.default)) for s in SWITCHES],
    bases=(_SpecMethods,), frozen=True)
EngineSpec.__module__ = __name__
EngineSpec.__doc__ = ("Switches of an engine variant, one field per Switch of the registry "
                      "(compile-time ones select the machine code, runtime ones describe the scene).")


def variant(spec) -> "EngineSpec":
    """The spec with every runtime switch at its default: specs that compile to the same
    machine code map to the same variant."""
    return EngineSpec(**{s.name: getattr(spec, s.name) if not s.runtime else s.default for s in SWITCHES})


def general_spec(dim: int = 3, **overrides) -> "EngineSpec":
    """The general build of a dimension: every term on (the body's default switches)."""
    on = dict(dim=dim, summation=False, energy=True, eos=TAIT, av=True, av_switch=AV_SWITCH_MM,
              conductivity=CONDUCTIVITY_PRESSURE, energy_asymmetric=False, visc=True,
              density_diffusion=DIFFUSION_MOLTENI, gravity=True, buoyancy=True, external=True, walls=True,
              adaptive_h=False, grad_h=False, pressure_energy=False, boundary_particles=True, shifting=True,
              free_slip=True, mirror=True, transport=True, periodic=(True, True, True),
              kernel=WENDLAND_C2, float32=False)
    on.update(overrides)
    return EngineSpec(**on)


def bytes_per_particle(spec, list_entries: float = 0.0) -> int:
    """Engine memory per particle (state, rates, scratch, grid, and a neighbour
    list of ``list_entries`` int32 entries per particle), in bytes."""
    return sum(a.nbytes(spec) for a in spec.arrays()) + 4 * math.ceil(list_entries)


def _lookup(cfg, key: str):
    """The config value at a dotted key (None where a model on the way is absent)."""
    node = cfg
    for part in key.split("."):
        node = getattr(node, part, None)
        if node is None:
            return None
    return node


def switches_of(cfg) -> dict[str, Any]:
    """Every switch's value for a scene (``cfg`` is read through the switches' config keys)."""
    out = {}
    for s in SWITCHES:
        value = _lookup(cfg, s.key)
        out[s.name] = s.of(value) if value is not None or s.of is _present else s.default
    return out


def pack_params(spec, cfg, inputs: dict) -> "Params":
    """The Params of a scene: each parameter from its config key, input or
    derivation, in registry order; a value outside its declared bounds is an error."""
    v: dict[str, Any] = {s.name: getattr(spec, s.name) for s in SWITCHES}
    for p in PARAMS:
        if p.derive is not None:
            value = p.derive(v)
        else:
            raw = inputs[p.key[1:]] if p.key.startswith("@") else _lookup(cfg, p.key)
            if raw is not None and p.index is not None:
                raw = raw[p.index] if p.index < len(raw) else None
            if raw is None:
                value = p.default(v) if callable(p.default) else p.default
            else:
                value = p.of(raw) if p.of is not None else raw
        value = float(value)
        if p.derive is None and raw is not None and (p.lo is not None or p.hi is not None):
            lo_bad = p.lo is not None and (value <= p.lo if p.open else value < p.lo)
            hi_bad = p.hi is not None and value > p.hi
            if lo_bad or hi_bad:
                raise ValueError(f"parameter {p.name} ({p.key}) = {value!r} is outside its bounds "
                                 f"{'(' if p.open else '['}{p.lo}, {p.hi}]")
        v[p.name] = value
    return Params(**{p.name: v[p.name] for p in PARAMS})
