"""Scene configuration: the one typed schema for every sphrun experiment.

This module is the only home of defaults, bounds and units.  A scene is a YAML
mapping validated by the pydantic models below; unknown keys are errors, and
every error is reported as one line naming the file, the key path and the
problem, e.g. ``configs/x.yaml: material.eos.gamma: must be > 1, got 0.5``.

Units are SI throughout (m, s, kg, Pa, J/kg, K).  The vertical axis is the
last coordinate (x in 1D, y in 2D, z in 3D); gravity is given as a vector.

The module needs nothing but pydantic: the models, their defaults and bounds,
and the cross-field rules that need no other part of sphrun
(:func:`check_rules`).  Reading a scene file, the formula and wall-geometry
checks and the one-line errors are :mod:`sphrun.loading`'s; ``load_config``,
``parse_config``, ``set_dotted`` and ``dump_config`` are importable from here
too and forward to it.
"""

from __future__ import annotations

import math
import re
import typing
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator

Vec = list[float]


class _Strict(BaseModel):
    """Base model: unknown keys are errors, numbers must be finite, and nothing is
    coerced (strict mode): ``true`` is not a count, ``'0.05'`` is not a time and
    ``1`` is not ``true``.  A float field takes an integer (``end: 1``)."""

    model_config = ConfigDict(extra="forbid", validate_default=True, strict=True)

    @field_validator("*", mode="after")
    @classmethod
    def _finite(cls, value: Any) -> Any:
        def bad(v: Any) -> bool:
            if isinstance(v, float):
                return not math.isfinite(v)
            if isinstance(v, (list, tuple)):
                return any(bad(u) for u in v)
            return False

        if bad(value):
            raise ValueError("must be a finite number")
        return value


# --------------------------------------------------------------------------- domain
class Domain(_Strict):
    """Axis-aligned box that holds the scene; a particle leaving it ends the run."""

    lo: Vec = Field(description="lower corner [m]")
    hi: Vec = Field(description="upper corner [m]")
    periodic: list[bool] = Field(
        [], description="per axis: true makes the domain periodic along it (particles leaving at hi "
                        "re-enter at lo and interact across the seam); default none")


# ------------------------------------------------------------------------ particles
class Perturb(_Strict):
    """Random initial perturbations (the paper's 'slightly different' initial state).

    ``pressure`` and ``energy`` are relative amplitudes (uniform in [-a, a]),
    ``velocity`` is an absolute amplitude [m/s] per component and ``position``
    a fraction of the particle spacing.
    """

    pressure: float = Field(0.0, ge=0.0, le=0.5)
    energy: float = Field(0.0, ge=0.0, le=0.5)
    velocity: float = Field(0.0, ge=0.0)
    position: float = Field(0.0, ge=0.0, le=0.5)


class Formulas(_Strict):
    """Initial fields as formulas of the coordinates x, y, z (see sphrun.expressions);
    they replace the block's uniform values."""

    velocity: Optional[list[str]] = Field(None, description="one formula per component [m/s]")
    pressure: Optional[str] = Field(None, description="[Pa]; sets the density (Tait) or energy (ideal gas)")
    density: Optional[str] = Field(None, description="[kg/m^3]")
    energy: Optional[str] = Field(None, description="thermal energy per unit mass [J/kg] (e.g. a point blast)")
    temperature: Optional[str] = Field(None, description="[K] (buoyancy)")


class _BlockFields(_Strict):
    velocity: Optional[Vec] = Field(None, description="initial velocity [m/s]; default 0")
    density: Optional[float] = Field(None, gt=0.0, description="initial density [kg/m^3]; default material.rho0")
    pressure: Optional[float] = Field(
        None, description="initial pressure [Pa]; sets the energy (ideal gas) or the density (Tait)"
    )
    energy: Optional[float] = Field(None, ge=0.0, description="thermal energy per unit mass [J/kg]")
    temperature: Optional[float] = Field(None, gt=0.0, description="initial temperature [K] (buoyancy)")
    fields: Optional[Formulas] = None
    hydrostatic: bool = Field(False, description="Tait fluid at rest under gravity: the exact hydrostatic "
                                                 "pressure and density, free surface at the block's top")
    boundary: bool = Field(False, description="fixed boundary particles (walls with full kernel support; "
                                              "pressure extrapolated from the fluid, Adami et al. 2012)")
    perturb: Perturb = Perturb()


class LatticeBlock(_BlockFields):
    """Particles on a regular lattice filling the box [lo, hi) at the given spacing."""

    kind: Literal["lattice"]
    lo: Vec
    hi: Vec
    spacing: Optional[float] = Field(None, gt=0.0, description="default: particles.spacing")
    spacing_factor: Optional[float] = Field(None, gt=0.0, description="spacing = this x particles.spacing "
                                                                      "(equal-mass blocks of different density)")
    arrangement: Literal["square", "hexagonal", "fcc"] = Field(
        "square", description="square (cubic) cells; 2D hexagonal: rows of a triangular lattice; 3D fcc: "
                              "face-centred cubic cells; both close-packed with spacing^D per particle, "
                              "fitted to the box")


class RandomBlock(_BlockFields):
    """``count`` particles placed uniformly at random in the box [lo, hi]."""

    kind: Literal["random"]
    lo: Vec
    hi: Vec
    count: int = Field(gt=0)


class PointsBlock(_BlockFields):
    """Particles at explicit positions; mass rho * spacing^D unless given."""

    kind: Literal["points"]
    positions: list[Vec] = Field(min_length=1)
    velocities: Optional[list[Vec]] = None
    mass: Optional[float] = Field(None, gt=0.0)


class MeshBlock(_BlockFields):
    """``mesh_fill``: fluid (or boundary particles) filling the inside of a closed triangle mesh
    (3D; STL, OBJ, PLY, OFF read by trimesh): the lattice of particles.spacing
    over the mesh's bounding box, kept inside by the generalised winding number
    (sphrun.meshes).  A relative ``file`` is relative to the config file."""

    kind: Literal["mesh_fill"]
    file: str = Field(min_length=1, description="the mesh file (relative to the config file's folder)")
    scale: float = Field(1.0, gt=0.0, description="vertex coordinates are multiplied by it (to metres)")
    offset: Optional[Vec] = Field(None, description="then shifted by it [m]")


Block = Annotated[Union[LatticeBlock, RandomBlock, PointsBlock, MeshBlock], Field(discriminator="kind")]


class Particles(_Strict):
    spacing: float = Field(gt=0.0, description="reference particle spacing dx [m]; h = kernel.hdx * dx")
    blocks: list[Block] = Field(min_length=1)


# --------------------------------------------------------------------------- kernel
class Kernel(_Strict):
    kind: Literal["cubic_spline", "wendland_c2", "quintic_spline", "wendland_c4", "wendland_c6"] = Field(
        "cubic_spline", description="cubic B-spline (the paper's), Wendland C2 (no pairing instability), the quintic "
                                    "spline (Morris 1996) scaled to the support 2h, Wendland C4 or C6 (Dehnen & Aly "
                                    "2012: more neighbours, less noise; use hdx ~2-2.5)")
    hdx: float = Field(1.3, gt=0.5, le=4.0, description="smoothing length h in units of the spacing")
    adaptive: bool = Field(False, description="per-particle h_i = hdx (m_i/rho_i)^(1/D), following the density "
                                              "(blocks of different spacing, strong compression)")
    h_max: Optional[float] = Field(None, gt=0.0, description="cap on the adaptive h [m]; default twice the "
                                                             "largest initial h (a particle held there is "
                                                             "counted and warned of)")
    grad_h: bool = Field(False, description="adaptive h solved with the density each step (rho_i = m_i (hdx/h_i)^D, "
                                            "Newton-Raphson) and the grad-h terms in momentum and energy, so energy "
                                            "is conserved with varying h (Springel & Hernquist 2002; Price 2012); "
                                            "needs adaptive: true and summation density")


# ------------------------------------------------------------------------- material
class IdealGas(_Strict):
    """p = (gamma - 1) rho E  (paper eq. 10); needs the energy equation."""

    kind: Literal["ideal_gas"]
    gamma: float = Field(1.4, gt=1.0)


class Tait(_Strict):
    """p = p0 ((rho/rho0)^gamma - 1), p0 = rho0 c0^2 / gamma  (paper eq. 11)."""

    kind: Literal["tait"]
    c0: float = Field(gt=0.0, le=3e8, description="reference sound speed [m/s]; Monaghan: c0 >= 10 |u|max")
    gamma: float = Field(7.0, ge=1.0)


EOS = Annotated[Union[IdealGas, Tait], Field(discriminator="kind")]


class Material(_Strict):
    rho0: float = Field(1000.0, gt=0.0, le=1e9, description="reference density [kg/m^3]")
    eos: EOS
    cv: float = Field(718.0, gt=0.0, description="specific heat at constant volume [J/(kg K)]; T = E / cv")
    energy: float = Field(0.0, ge=0.0, description="default thermal energy per unit mass [J/kg]")
    temperature: float = Field(293.15, gt=0.0, description="default temperature [K]")


# -------------------------------------------------------------------------- physics
class ViscositySwitch(_Strict):
    """A per-particle alpha that follows the flow; the pair uses alpha_ij =
    (alpha_i + alpha_j)/2 and beta alpha_ij / alpha.  alpha decays where the flow
    is smooth, with the time tau_i = h_i / (decay c_i).

    morris_monaghan (Morris & Monaghan 1997, J. Comput. Phys. 136, with the source
    term of Rosswog et al. 2000, Astron. Astrophys. 360):
    d alpha_i/dt = -(alpha_i - alpha_min) / tau_i + max(-div u_i, 0) (alpha - alpha_i);
    alpha starts at its maximum (the viscosity's alpha), since it rises over some steps.

    cullen_dehnen (Cullen & Dehnen 2010, Mon. Not. R. Astron. Soc. 408): alpha_i is
    raised at once to alpha h^2 A_i / (h^2 A_i + c_i^2), A_i = xi_i max(-d(div u_i)/dt, 0)
    with a shear limiter xi_i, where that exceeds it, and decays otherwise: alpha
    rises as a shock arrives and not in a steady compression, a rotation or behind
    the shock.  alpha starts at alpha_min, since it rises within a step."""

    kind: Literal["morris_monaghan", "cullen_dehnen"] = Field(
        "morris_monaghan", description="morris_monaghan (Morris & Monaghan 1997) or cullen_dehnen "
                                       "(Cullen & Dehnen 2010)")
    alpha_min: float = Field(0.1, ge=0.0, description="the floor alpha decays to in smooth flow")
    decay: float = Field(0.1, gt=0.0, le=1.0, description="C of the decay time tau = h / (C c); "
                                                          "0.1-0.2 (Morris & Monaghan 1997)")


class ArtificialViscosity(_Strict):
    """Monaghan's artificial viscosity (paper eq. 17)."""

    alpha: float = Field(1.0, ge=0.0, description="alpha (with a switch: its maximum)")
    beta: float = Field(2.0, ge=0.0, description="beta (with a switch: at alpha; scaled with alpha_ij)")
    eta: float = Field(0.1, gt=0.0, le=1.0, description="eta / h in mu_ij")
    switch: Optional[ViscositySwitch] = Field(None, description="a per-particle alpha (shocks only); default "
                                                                "a constant alpha everywhere")


class ArtificialConductivity(_Strict):
    """Artificial conductivity of thermal energy (Price 2008, J. Comput. Phys. 227):
    dE_i/dt += sum_j m_j alpha_u v_sig (E_i - E_j) / rhobar_ij  r^_ij . grad_i W_ij,
    with v_sig = sqrt(|p_i - p_j| / rhobar_ij) (pressure, Price 2008),
    |u_ij . r^_ij| (velocity, Wadsley et al. 2008; for flows with gravity, where
    a pressure gradient is in equilibrium) or (c_i + c_j)/2 (sound; Noh 1987's
    heat flux, which also acts where the pressure is even, as in a wall-heated
    gas).  It smooths the energy across a contact discontinuity, so the pressure
    there carries no blip; energy is exchanged in pairs, so the total is conserved."""

    alpha_u: float = Field(1.0, gt=0.0, le=10.0, description="alpha_u; Price 2008 uses 1")
    signal: Literal["pressure", "velocity", "sound"] = Field(
        "pressure", description="v_sig from the pressure jump (Price 2008), the approach speed (Wadsley et al. "
                                "2008) or the mean sound speed (sound: Noh 1987's heat flux; it acts where the "
                                "pressure is even too, against wall heating, and widens contacts)")


class Viscosity(_Strict):
    """Physical viscosity, Morris et al. 1997 form of the Laplacian (paper eq. 19)."""

    model: Literal["morris1997"] = "morris1997"
    nu: float = Field(ge=0.0, description="kinematic viscosity [m^2/s]")


class Buoyancy(_Strict):
    """Foster and Metaxas 1997 buoyancy (paper eq. 20): a = -beta (T - T0) g."""

    beta: float = Field(ge=0.0, description="thermal expansion coefficient [1/K]")
    T0: float = Field(293.15, gt=0.0, description="reference temperature [K]")


class PushForce(_Strict):
    """A scripted push: acceleration applied to particles inside a box over a time window.

    It stands in for the paper's interactive mouse perturbation.
    """

    kind: Literal["push"] = "push"
    lo: Vec
    hi: Vec
    t_start: float = Field(0.0, ge=0.0)
    t_end: float = Field(gt=0.0)
    acceleration: Vec = Field(description="[m/s^2]")


class TransportVelocity(_Strict):
    """Transport-velocity correction (Adami, Hu & Adams 2013, J. Comput. Phys. 241):
    particles are advected with v + dt/2 a_b, a_b = -(p_b/m_i) sum_j (V_i^2 + V_j^2) grad_i W_ij,
    which keeps them evenly spread (no tensile instability in internal flows)."""

    background_pressure: float = Field(gt=0.0, description="p_b [Pa]; Adami et al. use about rho0 c0^2")


class DensityDiffusion(_Strict):
    """Density diffusion (delta-SPH) in the continuity equation, against the pressure
    noise of weakly compressible flows, between fluid particles:
    drho_i/dt += 2 delta h c0 sum_j [(rho_i - rho_j) - correction_ij] (-r_ij . grad_i W_ij)/r^2 V_j.

    molteni: no correction (Molteni & Colagrossi 2009, Comput. Phys. Commun. 180);
    antuono: the renormalised density gradient, (grad rho_i + grad rho_j)/2 . r_ij
    (Antuono et al. 2010, Comput. Phys. Commun. 181; Marrone et al. 2011), which
    vanishes for any linear density field; fourtakas: the hydrostatic density
    difference (Fourtakas et al. 2019, Comput. Fluids 190; DualSPHysics' default),
    so a tank at rest stays at rest."""

    kind: Literal["molteni", "antuono", "fourtakas"] = Field(
        "molteni", description="molteni (Molteni & Colagrossi 2009), antuono (Antuono et al. 2010, renormalised "
                               "gradient) or fourtakas (Fourtakas et al. 2019, hydrostatic part subtracted)")
    delta: float = Field(0.1, ge=0.0, le=1.0, description="delta; 0.1 is the usual choice")


class Shifting(_Strict):
    """Particle shifting (Lind et al. 2012, J. Comput. Phys. 231, in the form of
    Skillen et al. 2013 with the tensile term of Monaghan 2000), so particles
    spread evenly instead of lining up into strings: each drift moves a fluid
    particle by dr_i = -A h |u_i| dt grad C_i, with the concentration gradient
    grad C_i = sum_j [1 + R (W_ij / W(dx))^n] grad_i W_ij V_j, V_j = m_j / rho0
    (the concentration counts particles).  Near a free surface (the divergence
    of the position, -sum_j r_ij . grad_i W_ij V_j,
    below ``surface``; D inside the fluid) only the part along the surface is
    kept (Lind et al. 2012).  The shifted particle's velocity and (continuity
    density) its density follow the Taylor expansion, du/dt += (s . grad) u,
    drho/dt += s . grad rho, as in Lind et al. 2012."""

    kind: Literal["lind"] = Field("lind", description="lind: Lind et al. 2012 / Skillen et al. 2013")
    coefficient: float = Field(2.0, gt=0.0, le=100.0, description="A, the shifting coefficient (DualSPHysics: 2)")
    tensile: float = Field(0.2, ge=0.0, le=1.0, description="R, the tensile-term coefficient")
    exponent: int = Field(4, ge=1, le=8, description="n, the tensile-term exponent")
    surface: Optional[float] = Field(
        None, gt=0.0, description="free-surface threshold on the divergence of the position; default 1.5 in 2D, "
                                  "2.75 in 3D (0.75 D in 1D); set it above D to treat every particle as surface")


class Physics(_Strict):
    density: Literal["summation", "continuity"] = Field(
        "continuity", description="summation (eq. 2) or continuity equation (eq. 15)"
    )
    energy_equation: bool = Field(False, description="evolve thermal energy with eq. 16")
    energy_form: Literal["symmetric", "asymmetric"] = Field(
        "symmetric", description="symmetric: eq. 16, both particles' p/rho^2; asymmetric: the particle's own, "
                                 "dE_i/dt = p_i/rho_i^2 sum_j m_j u_ij . grad W_ij + viscous heating (the first "
                                 "law per particle, Monaghan 1992; keeps E > 0 next to a strong contact)")
    formulation: Literal["density_energy", "pressure_energy"] = Field(
        "density_energy", description="density_energy: p_i = (gamma - 1) rho_i E_i from the summed density "
                                      "(eqs. 2, 10); pressure_energy: p_i = (gamma - 1) sum_j m_j E_j W_ij, the "
                                      "pressure summed like the density (Saitoh & Makino 2013; Hopkins 2013), so "
                                      "a contact in pressure equilibrium carries no pressure blip from the "
                                      "density's smoothing; an ideal gas with summation density")
    artificial_conductivity: Optional[ArtificialConductivity] = Field(
        None, description="artificial conductivity of thermal energy (Price 2008); needs the energy equation")
    artificial_viscosity: Optional[ArtificialViscosity] = ArtificialViscosity()
    viscosity: Optional[Viscosity] = None
    gravity: Optional[Vec] = Field(None, description="[m/s^2], e.g. [0, 0, -9.81]")
    buoyancy: Optional[Buoyancy] = None
    external_forces: list[PushForce] = []
    transport_velocity: Optional[TransportVelocity] = Field(
        None, description="advect particles with a transport velocity (internal flows; needs summation density)")
    density_diffusion: Optional[DensityDiffusion] = Field(
        None, description="density diffusion (delta-SPH) in the continuity equation; needs a Tait fluid and "
                          "physics.density: continuity")
    shifting: Optional[Shifting] = Field(None, description="particle shifting (Lind et al. 2012)")
    wall_slip: Literal["no_slip", "free_slip"] = Field(
        "no_slip", description="boundary particles: no_slip (artificial and physical viscosity act between fluid "
                               "and wall, the wall at rest) or free_slip for free-surface flows (no physical "
                               "viscosity against the wall, the artificial viscosity on the normal approach "
                               "only, and a wall pressure of at least 0: walls push and never pull)")


# ----------------------------------------------------------------------- boundaries
class Response(_Strict):
    """Collision response (section IV-D): the normal velocity is reflected and
    scaled by ``restitution`` (bounce), the tangential velocity scaled by
    ``1 - friction`` (repel/friction)."""

    restitution: float = Field(0.5, ge=0.0, le=1.0)
    friction: float = Field(0.0, ge=0.0, le=1.0)


MIRROR_DOC = ("a reflecting wall: every particle within the kernel's reach of the plane sees the mirror "
              "images of its neighbours and of itself (position and normal velocity reflected, density, "
              "pressure, energy and h the same; a Tait fluid's images add the hydrostatic pressure difference "
              "p_j' = p_j + rho_j g . (x_j' - x_j)), so the fluid up to the wall has full kernel support and "
              "the wall is free slip; the collision response stays as a backstop")


class PlaneBoundary(_Strict):
    """Infinite plane; the fluid is on the side ``normal`` points to."""

    kind: Literal["plane"]
    point: Vec
    normal: Vec
    response: Response = Response()
    mirror: bool = Field(False, description=MIRROR_DOC)


class BoxBoundary(_Strict):
    """Closed box container: its faces as inward-facing planes."""

    kind: Literal["box"]
    lo: Vec
    hi: Vec
    response: Response = Response()
    mirror: bool = Field(False, description="every face is a mirror wall (as plane.mirror; where two or three "
                                            "faces meet, the images across the corner too)")


class PolygonBoundary(_Strict):
    """Closed 2D polygon (convex or concave) of segments; fluid inside or outside."""

    kind: Literal["polygon"]
    vertices: list[Vec] = Field(min_length=3)
    fluid: Literal["inside", "outside"] = "inside"
    response: Response = Response()


class WallBoundary(_Strict):
    """A finite wall: a segment (2D, two vertices) or a planar convex polygon (3D).

    ``normal`` points to the fluid side; a ``two_sided`` wall blocks from both sides.
    """

    kind: Literal["wall"]
    vertices: list[Vec] = Field(min_length=2)
    normal: Optional[Vec] = None
    two_sided: bool = False
    response: Response = Response()


class FunnelBoundary(_Strict):
    """A funnel around a vertical axis, two-sided walls.

    A downward funnel has ``bottom_half_width < top_half_width`` (the opening at
    the bottom); an upward funnel the reverse.  In 3D it is a regular
    ``sides``-gon frustum.
    """

    kind: Literal["funnel"]
    axis: Vec = Field(description="horizontal coordinates of the axis (D-1 values)")
    top: float
    bottom: float
    top_half_width: float = Field(gt=0.0)
    bottom_half_width: float = Field(gt=0.0)
    sides: int = Field(4, ge=3, le=64)
    response: Response = Response()


class PivotBoundary(_Strict):
    """A pivot obstacle: a wedge (2D) or pyramid (3D) with its apex up, two-sided walls."""

    kind: Literal["pivot"]
    axis: Vec = Field(description="horizontal coordinates of the apex (D-1 values)")
    apex: float = Field(description="height of the apex [m]")
    base: float = Field(description="height of the base [m]")
    half_width: float = Field(gt=0.0)
    sides: int = Field(4, ge=3, le=64)
    response: Response = Response()


class MeshBoundary(_Strict):
    """Walls from a triangle mesh file (3D; STL, OBJ, PLY, OFF read by trimesh):
    a closed convex mesh is a solid (particles inside are pushed out through the
    nearest face, as the pivot); any other mesh is two-sided triangles the fluid
    cannot cross (sphrun.meshes: mind sharp edges).  At most 5000 triangles
    (each wall is tested against every particle each step).  A relative
    ``file`` is relative to the config file."""

    kind: Literal["mesh"]
    file: str = Field(min_length=1, description="the mesh file (relative to the config file's folder)")
    scale: float = Field(1.0, gt=0.0, description="vertex coordinates are multiplied by it (to metres)")
    offset: Optional[Vec] = Field(None, description="then shifted by it [m]")
    response: Response = Response()


Boundary = Annotated[
    Union[PlaneBoundary, BoxBoundary, PolygonBoundary, WallBoundary, FunnelBoundary, PivotBoundary, MeshBoundary],
    Field(discriminator="kind"),
]


# ------------------------------------------------------------------ time and output
class Time(_Strict):
    """Time-step control: fixed ``dt`` or adaptive from named limits.

    Adaptive dt = min(cfl h / (c + |u|)max      [convective],
                      force_factor sqrt(h / |a|max) [force],
                      viscous_factor h^2 / nu     [viscous]).
    """

    end: float = Field(gt=0.0, description="end time [s]")
    dt: Optional[float] = Field(None, gt=0.0, description="fixed time step [s]; default adaptive")
    cfl: float = Field(0.25, gt=0.0, le=10.0, description="Courant number of the convective limit")
    force_factor: float = Field(0.25, gt=0.0, le=10.0)
    viscous_factor: float = Field(0.125, gt=0.0, le=10.0)
    dt_max: Optional[float] = Field(None, gt=0.0, description="upper bound on the adaptive dt [s]")
    max_steps: Optional[int] = Field(None, gt=0)


class Output(_Strict):
    frames: int = Field(50, ge=1, le=100000, description="number of frames after the initial one")


class Checks(_Strict):
    """Stability checks run every step (a violation stops the run as unstable)."""

    cfl_max: float = Field(1.0, gt=0.0, description="bound on the paper's CFL number u_max dt / dx")
    density_factor: Optional[float] = Field(
        None, gt=1.0, description="unstable if rho/rho0 leaves [1/f, f]; default off"
    )
    energy_growth: Optional[float] = Field(
        None, gt=0.0, description="unstable if total energy grows by more than this fraction of its scale "
                                  "(max of |E0| and the largest kinetic energy); for unforced scenes"
    )
    warn: list[Literal["cfl", "domain", "density", "energy", "wall", "positivity"]] = Field(
        [], description="checks that warn (first step and count recorded) instead of stopping the run; "
                        "non-finite values always stop it")


class Run(_Strict):
    threads: Optional[int] = Field(None, ge=1, description="numba threads; default the cores other work "
                                                           "leaves free, looked at while the run goes on")
    precision: Literal["float64", "float32"] = Field(
        "float64", description="float64, or float32: particle arrays in float32 and the pair loops computed "
                               "in float32 (faster, half the memory traffic); time, the kicks and drift and "
                               "the observables' sums stay float64")
    cell_size: Literal["auto", "support", "half_support"] = Field(
        "auto", description="neighbour grid cells, walked to build the neighbour list: the list radius "
                            "(1 + skin) 2h (the paper's grid, 3^D cells searched), half of it (5^D cells, "
                            "fewer candidate pairs), or auto: half in 3D, where that is 1.2x faster, the "
                            "whole radius in 1D and 2D, where it makes no difference")
    neighbour_skin: float = Field(
        0.1, ge=0.0, le=1.0,
        description="Verlet-list skin as a fraction of the kernel support 2h: the neighbour list holds "
                    "every particle within (1 + skin) 2h and is rebuilt once a particle has moved "
                    "skin h; 0 rebuilds it every step")


class Probe(_Strict):
    """A probe: a fluid quantity read at a point (or averaged over a sensor) every
    ``every`` seconds, by a Shepard-normalised SPH interpolation of the fluid
    particles within the kernel support (boundary particles excluded):
    q(x) = sum_f q_f W(x - x_f, h) V_f / sum_f W(x - x_f, h) V_f, V_f = m_f / rho_f.
    With ``span`` the value is the mean over ``points`` points evenly spread on the
    segment from at - span/2 to at + span/2 (a pressure sensor of finite size).
    A point with no fluid within the support reads NaN (a dry probe), and so does
    one whose kernel sum sum_f W V_f is below ``wet`` (default 0).

    ``elevation`` (a line gauge) reads the free surface along the segment: the
    height where the kernel sum sum_f W V_f falls to 1/2.  ``flux`` (a flux
    gauge) reads the mass flow rate through a section, the plane through ``at``
    normal to ``normal`` within ``radius`` of it: Q = integral over the section
    of sum_f m_f (u_f.n) W(x - x_f, h) dA, on a grid of pitch particles.spacing / 2."""

    name: str = Field(pattern=r"^[A-Za-z0-9_\-]+$", description="the probe's name (unique in a scene)")
    quantity: Literal["pressure", "density", "velocity", "elevation", "flux"] = Field(
        "pressure", description="what it reads: pressure, density, velocity at a point or over a span; "
                                "elevation of the free surface along the span (a line gauge); flux, the mass "
                                "flow rate through a section (normal, radius)")
    at: Vec = Field(description="the point [m]")
    span: Optional[Vec] = Field(None, description="a sensor's extent [m]: the segment at +- span/2")
    points: int = Field(1, ge=1, le=1000, description="points averaged over the span")
    every: Optional[float] = Field(None, gt=0.0, description="sampling interval [s]; default time.end / 1000 "
                                                             "(sampled at the first step at or after each time)")
    normal: Optional[Vec] = Field(None, description="flux: the section's normal; flow along it counts positive")
    radius: Optional[float] = Field(None, gt=0.0, description="flux: the section's half-width (2D) or radius "
                                                              "(3D) [m]")
    wet: float = Field(0.0, ge=0.0, le=1.0, description="pressure, density, velocity: a point reads the fluid "
                       "only where its kernel sum sum_f W V_f is at least this (1 inside the fluid, about 1/2 "
                       "at a wall's face or a free surface); below, it is dry (NaN).  0: wet wherever fluid is "
                       "within the support, where a lone particle at its edge sets the value")


class SceneConfig(_Strict):
    """A complete sphrun scene."""

    name: Optional[str] = Field(None, description="the run's folder name under --results; default: the file "
                                                 "name, made a valid folder name")
    description: str = ""
    dimension: Literal[1, 2, 3]
    seed: int = Field(0, ge=0)
    domain: Domain
    particles: Particles
    kernel: Kernel = Kernel()
    material: Material
    physics: Physics = Physics()
    boundaries: list[Boundary] = []
    time: Time
    output: Output = Output()
    checks: Checks = Checks()
    run: Run = Run()
    probes: list[Probe] = Field([], description="probes sampled during the run")

    @field_validator("dimension", mode="before")
    @classmethod
    def _dimension_is_an_integer(cls, value: Any) -> Any:
        if type(value) is not int:  # Literal[1, 2, 3] alone takes true as 1 and 2.0 as 2
            raise ValueError("must be 1, 2 or 3")
        return value

    @field_validator("name")
    @classmethod
    def _folder(cls, value: Optional[str]) -> Optional[str]:
        if value is not None:
            check_folder_name(value)
        return value


NAME_MAX = 200


def check_folder_name(name: str) -> None:
    """Raise ValueError unless ``name`` is a single folder name: letters, digits,
    ``_ . -``, at most NAME_MAX characters, not ``.`` or ``..``."""
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise ValueError("must be a single folder name (letters, digits, _ . -)")
    if name in (".", ".."):
        raise ValueError("must be a single folder name, not '.' or '..'")
    if len(name) > NAME_MAX:
        raise ValueError(f"must be a folder name of at most {NAME_MAX} characters, got {len(name)}")


def folder_name(text: str) -> str:
    """A valid scene name made from any text (a file name): every character other
    than letters, digits, ``_ . -`` becomes ``_`` (``my scene`` -> ``my_scene``),
    a name of dots only becomes underscores, an empty one ``run``."""
    name = re.sub(r"[^A-Za-z0-9_.\-]", "_", text)[:NAME_MAX]
    if name and not name.strip("."):
        name = "_" * len(name)
    return name or "run"


def grid_reach(cfg: "SceneConfig") -> int:
    """Cells searched along each axis on either side: 1 (cells of 2h) or 2 (cells of h)."""
    size = cfg.run.cell_size
    if size == "auto":
        size = "half_support" if cfg.dimension == 3 else "support"
    return 2 if size == "half_support" else 1


# ---------------------------------------------------------------- cross-field rules
class RuleError(Exception):
    """A broken cross-field rule: the dotted key path and what is wrong."""

    def __init__(self, path: str, message: str):
        super().__init__(path, message)
        self.path = path
        self.message = message


def check_rules(cfg: SceneConfig) -> None:
    """Cross-field rules the field types cannot express (vector lengths, boxes,
    blocks inside the domain, terms that need each other); raise RuleError for
    the first broken one.  Formulas and wall geometry are checked by the loader."""
    d = cfg.dimension

    def vec(path: str, v: Optional[Vec], n: int = d) -> None:
        if v is not None and len(v) != n:
            raise RuleError(path, f"must have {n} components for dimension {d}, got {len(v)}")

    def box(path: str, lo: Vec, hi: Vec) -> None:
        vec(path + ".lo", lo)
        vec(path + ".hi", hi)
        for k in range(d):
            if not hi[k] > lo[k]:
                raise RuleError(path + ".hi", f"must exceed lo in every component, got lo={lo} hi={hi}")

    box("domain", cfg.domain.lo, cfg.domain.hi)
    if cfg.domain.periodic:
        vec("domain.periodic", cfg.domain.periodic)
        reach = grid_reach(cfg)
        support = 2.0 * cfg.kernel.hdx * cfg.particles.spacing
        for k, per in enumerate(cfg.domain.periodic):
            length = cfg.domain.hi[k] - cfg.domain.lo[k]
            if per and math.floor(length * reach / support) < 2 * reach + 1:
                raise RuleError("domain.periodic", f"axis {k}: a periodic length of {length:g} m needs at least "
                                                   f"{(2 * reach + 1) / reach:g} kernel supports "
                                                   f"(support 2h = {support:g} m)")
    for key, v in (("domain.lo", cfg.domain.lo), ("domain.hi", cfg.domain.hi)):
        if any(abs(c) > 1e9 for c in v):
            raise RuleError(key, f"coordinates must lie within +-1e9 m, got {v}")
    extent = max(h - l for l, h in zip(cfg.domain.lo, cfg.domain.hi))
    if cfg.particles.spacing > extent:
        raise RuleError("particles.spacing", f"must not exceed the domain's size ({extent:g} m), "
                                             f"got {cfg.particles.spacing:g}")
    for i, b in enumerate(cfg.particles.blocks):
        p = f"particles.blocks.{i}"
        vec(p + ".velocity", b.velocity)
        if isinstance(b, LatticeBlock) and b.spacing is not None and b.spacing_factor is not None:
            raise RuleError(p + ".spacing_factor", "give either spacing or spacing_factor, not both")
        if isinstance(b, LatticeBlock) and b.arrangement != "square" and d != {"hexagonal": 2, "fcc": 3}[b.arrangement]:
            raise RuleError(p + ".arrangement", f"{b.arrangement} is a {'2D' if b.arrangement == 'hexagonal' else '3D'} "
                                                f"arrangement; this scene is {d}D")
        if isinstance(b, LatticeBlock) and b.spacing is not None and b.spacing > extent:
            raise RuleError(p + ".spacing", f"must not exceed the domain's size ({extent:g} m), got {b.spacing:g}")
        if isinstance(b, (LatticeBlock, RandomBlock)):
            box(p, b.lo, b.hi)
            for k in range(d):
                if b.lo[k] < cfg.domain.lo[k] or b.hi[k] > cfg.domain.hi[k]:
                    raise RuleError(p, f"block [{b.lo}, {b.hi}] reaches outside the domain "
                                       f"[{cfg.domain.lo}, {cfg.domain.hi}]")
        if isinstance(b, MeshBlock):
            if d != 3:
                raise RuleError(p + ".kind", "mesh_fill needs dimension 3")
            vec(p + ".offset", b.offset)
        if isinstance(b, PointsBlock):
            for j, x in enumerate(b.positions):
                vec(f"{p}.positions.{j}", x)
                if any(x[k] < cfg.domain.lo[k] or x[k] > cfg.domain.hi[k] for k in range(d)):
                    raise RuleError(f"{p}.positions.{j}", f"{x} is outside the domain "
                                                          f"[{cfg.domain.lo}, {cfg.domain.hi}]")
            if b.velocities is not None:
                if len(b.velocities) != len(b.positions):
                    raise RuleError(p + ".velocities", "must have one entry per position")
                for j, u in enumerate(b.velocities):
                    vec(f"{p}.velocities.{j}", u)
        if b.pressure is not None and b.energy is not None:
            raise RuleError(p + ".pressure", "give either pressure or energy, not both")
        fx = b.fields
        if fx is not None and fx.energy is not None:
            if b.pressure is not None or fx.pressure is not None or b.energy is not None:
                raise RuleError(p + ".fields.energy", "give either pressure or energy, not both")
            if not cfg.physics.energy_equation:
                raise RuleError(p + ".fields.energy", "needs the energy equation (physics.energy_equation: true)")
        if b.fields is not None and b.fields.velocity is not None:
            vec(p + ".fields.velocity", b.fields.velocity)
        if b.hydrostatic:
            g = cfg.physics.gravity
            if not isinstance(cfg.material.eos, Tait):
                raise RuleError(p + ".hydrostatic", "needs a Tait fluid (material.eos.kind: tait)")
            if g is None or sum(1 for c in g if c != 0.0) != 1:
                raise RuleError(p + ".hydrostatic", "needs physics.gravity along one axis")
            if not isinstance(b, (LatticeBlock, RandomBlock)):
                raise RuleError(p + ".hydrostatic", "needs a lattice or random block (its top is the surface)")
            if b.pressure is not None or (b.fields is not None and (b.fields.pressure or b.fields.density)):
                raise RuleError(p + ".hydrostatic", "sets the pressure itself: remove pressure/fields")
        if b.pressure is not None and isinstance(cfg.material.eos, IdealGas) and b.pressure <= 0:
            raise RuleError(p + ".pressure", f"must be > 0 for an ideal gas, got {b.pressure}")
        if b.pressure is not None and isinstance(cfg.material.eos, Tait):
            p0 = cfg.material.rho0 * cfg.material.eos.c0**2 / cfg.material.eos.gamma
            if b.pressure <= -p0:
                raise RuleError(p + ".pressure", f"must be > -p0 = {-p0:g} Pa for this Tait EOS, got {b.pressure}")
    walls = [i for i, b in enumerate(cfg.particles.blocks) if b.boundary]
    if walls:
        if len(walls) == len(cfg.particles.blocks):
            raise RuleError("particles.blocks", "every block is a boundary: at least one must be fluid")
        if not isinstance(cfg.material.eos, Tait):
            raise RuleError(f"particles.blocks.{walls[0]}.boundary", "boundary particles need a Tait fluid")
        for i in walls:
            b = cfg.particles.blocks[i]
            if b.velocity is not None or (b.fields is not None and b.fields.velocity) or b.perturb.velocity:
                raise RuleError(f"particles.blocks.{i}.velocity", "boundary particles are at rest")
    ph = cfg.physics
    vec("physics.gravity", ph.gravity)
    for i, f in enumerate(ph.external_forces):
        box(f"physics.external_forces.{i}", f.lo, f.hi)
        vec(f"physics.external_forces.{i}.acceleration", f.acceleration)
        if not f.t_end > f.t_start:
            raise RuleError(f"physics.external_forces.{i}.t_end", "must exceed t_start")
    if cfg.checks.energy_growth is not None and ph.external_forces:
        raise RuleError("checks.energy_growth", "scripted pushes add energy: the check needs a scene without them")
    if isinstance(cfg.material.eos, IdealGas) and not ph.energy_equation:
        raise RuleError("physics.energy_equation", "must be true for material.eos.kind = ideal_gas")
    if cfg.kernel.grad_h and not (cfg.kernel.adaptive and ph.density == "summation"):
        raise RuleError("kernel.grad_h", "needs kernel.adaptive: true and physics.density: summation")
    if ph.formulation == "pressure_energy" and not (isinstance(cfg.material.eos, IdealGas)
                                                    and ph.density == "summation"):
        raise RuleError("physics.formulation", "pressure_energy needs an ideal gas (material.eos.kind: ideal_gas) "
                                               "and physics.density: summation (the pressure is summed with it)")
    if ph.artificial_conductivity is not None and not ph.energy_equation:
        raise RuleError("physics.artificial_conductivity", "needs the energy equation (physics.energy_equation: "
                                                           "true)")
    if ph.energy_form != "symmetric" and not ph.energy_equation:
        raise RuleError("physics.energy_form", "needs the energy equation (physics.energy_equation: true)")
    av = ph.artificial_viscosity
    if av is not None and av.switch is not None and av.switch.alpha_min > av.alpha:
        raise RuleError("physics.artificial_viscosity.switch.alpha_min",
                        f"must not exceed alpha ({av.alpha:g}), the switch's maximum, got {av.switch.alpha_min:g}")
    if cfg.kernel.adaptive and (ph.transport_velocity is not None or walls):
        raise RuleError("kernel.adaptive", "adaptive smoothing lengths do not combine with the transport "
                                           "velocity or boundary particles")
    if ph.transport_velocity is not None and ph.density != "summation":
        raise RuleError("physics.transport_velocity", "needs physics.density: summation")
    if ph.density_diffusion is not None:
        if ph.density != "continuity":
            raise RuleError("physics.density_diffusion", "needs physics.density: continuity")
        if not isinstance(cfg.material.eos, Tait):
            raise RuleError("physics.density_diffusion", "needs a Tait fluid (its coefficient is delta h c0)")
    if ph.density_diffusion is not None and ph.density_diffusion.kind == "fourtakas" and ph.gravity is None:
        raise RuleError("physics.density_diffusion.kind", "fourtakas subtracts the hydrostatic part: it needs "
                                                          "physics.gravity")
    if ph.wall_slip != "no_slip" and not walls:
        raise RuleError("physics.wall_slip", "applies to boundary particles: the scene has none")
    mirrors = [i for i, b in enumerate(cfg.boundaries) if getattr(b, "mirror", False)]
    if mirrors:
        at = f"boundaries.{mirrors[0]}.mirror"
        for key, on in (("physics.transport_velocity", ph.transport_velocity is not None),
                        ("physics.shifting", ph.shifting is not None),
                        ("physics.density_diffusion.kind: antuono",
                         ph.density_diffusion is not None and ph.density_diffusion.kind == "antuono"),
                        (f"boundary particles (particles.blocks.{walls[0] if walls else 0}.boundary)", bool(walls))):
            if on:
                raise RuleError(at, f"mirror walls do not combine with {key}")
        periodic = list(cfg.domain.periodic or [])
        for i in mirrors:
            b = cfg.boundaries[i]
            normals = [b.normal] if isinstance(b, PlaneBoundary) else \
                [[1.0 if k == d else 0.0 for k in range(cfg.dimension)] for d in range(cfg.dimension)]
            for n in normals:
                if any(k < len(periodic) and periodic[k] and n[k] != 0.0 for k in range(len(n))):
                    raise RuleError(f"boundaries.{i}.mirror", "a mirror wall across a periodic axis")
                across = ph.gravity is not None and abs(sum(nk * gk for nk, gk in zip(n, ph.gravity))) > 0.0
                if across and cfg.material.eos.kind == "ideal_gas":
                    raise RuleError(f"boundaries.{i}.mirror", "a mirror wall across gravity in an ideal gas: "
                                    "the images carry their particle's pressure, without the hydrostatic part "
                                    "a floor needs (a Tait fluid's images carry it; or use boundary particles)")
                if across and cfg.kernel.grad_h:
                    raise RuleError(f"boundaries.{i}.mirror", "a mirror wall across gravity with kernel.grad_h: "
                                    "the images' hydrostatic pressure has no grad-h factor")
    if ph.shifting is not None and cfg.kernel.adaptive:
        raise RuleError("physics.shifting", "does not combine with adaptive smoothing lengths")
    names = set()
    for i, pr in enumerate(cfg.probes):
        vec(f"probes.{i}.at", pr.at)
        vec(f"probes.{i}.span", pr.span)
        if pr.name in names:
            raise RuleError(f"probes.{i}.name", f"{pr.name!r} names another probe too")
        names.add(pr.name)
        if any(pr.at[k] < cfg.domain.lo[k] or pr.at[k] > cfg.domain.hi[k] for k in range(d)):
            raise RuleError(f"probes.{i}.at", f"{pr.at} is outside the domain [{cfg.domain.lo}, {cfg.domain.hi}]")
        p = f"probes.{i}"
        if pr.quantity == "flux":
            if pr.normal is None:
                raise RuleError(p + ".normal", "a flux probe needs the section's normal")
            vec(p + ".normal", pr.normal)
            if math.hypot(*pr.normal) == 0.0:
                raise RuleError(p + ".normal", "is the zero vector")
            if d > 1 and pr.radius is None:
                raise RuleError(p + ".radius", "a flux probe needs the section's radius (half-width in 2D)")
        else:
            for key in ("normal", "radius"):
                if getattr(pr, key) is not None:
                    raise RuleError(f"{p}.{key}", "only a flux probe takes it")
        if pr.wet > 0.0 and pr.quantity in ("flux", "elevation"):
            raise RuleError(f"{p}.wet", f"a {pr.quantity} probe reads the kernel sum itself: wet does not apply")
        if pr.quantity == "elevation":
            if d == 1:
                raise RuleError(p + ".quantity", "elevation needs a vertical axis: dimension 2 or 3")
            if pr.span is None or math.hypot(*pr.span) == 0.0 or pr.points < 2:
                raise RuleError(p + ".span", "an elevation probe reads along a span (bottom to top) of at least "
                                             "2 points")
    if ph.buoyancy is not None and ph.gravity is None:
        raise RuleError("physics.buoyancy", "needs physics.gravity (buoyancy acts against gravity)")
    for i, b in enumerate(cfg.boundaries):
        p = f"boundaries.{i}"
        if isinstance(b, PlaneBoundary):
            vec(p + ".point", b.point)
            vec(p + ".normal", b.normal)
            if math.hypot(*b.normal) == 0.0:
                raise RuleError(p + ".normal", "must be non-zero")
        elif isinstance(b, BoxBoundary):
            box(p, b.lo, b.hi)
        elif isinstance(b, PolygonBoundary):
            if d != 2:
                raise RuleError(p + ".kind", "polygon boundaries are 2D; use walls in 3D")
            for j, v in enumerate(b.vertices):
                vec(f"{p}.vertices.{j}", v)
        elif isinstance(b, WallBoundary):
            for j, v in enumerate(b.vertices):
                vec(f"{p}.vertices.{j}", v)
            vec(p + ".normal", b.normal)
            if d == 1:
                raise RuleError(p + ".kind", "walls need dimension 2 or 3; use a plane in 1D")
            if d == 2 and len(b.vertices) != 2:
                raise RuleError(p + ".vertices", "a 2D wall is a segment: give exactly 2 vertices")
            if d == 3 and len(b.vertices) < 3:
                raise RuleError(p + ".vertices", "a 3D wall is a polygon: give at least 3 vertices")
        elif isinstance(b, (FunnelBoundary, PivotBoundary)):
            if d == 1:
                raise RuleError(p + ".kind", f"a {b.kind} needs dimension 2 or 3")
            vec(p + ".axis", b.axis, d - 1)
        if isinstance(b, MeshBoundary):
            if d != 3:
                raise RuleError(p + ".kind", "mesh walls need dimension 3")
            vec(p + ".offset", b.offset)
        if isinstance(b, FunnelBoundary) and not b.top > b.bottom:
            raise RuleError(p + ".top", f"must exceed bottom, got top={b.top} bottom={b.bottom}")
        if isinstance(b, PivotBoundary) and not b.apex > b.base:
            raise RuleError(p + ".apex", f"must exceed base, got apex={b.apex} base={b.base}")


# ------------------------------------------------------ tags, the loader's functions
#: The models of the tagged unions (and the push force) by their ``kind`` tag.
KINDS: dict[str, type[BaseModel]] = {
    typing.get_args(m.model_fields["kind"].annotation)[0]: m
    for m in (LatticeBlock, RandomBlock, PointsBlock, MeshBlock, IdealGas, Tait, PlaneBoundary, BoxBoundary,
              PolygonBoundary, WallBoundary, FunnelBoundary, PivotBoundary, MeshBoundary, PushForce)
}

_LOADING = ("load_config", "parse_config", "set_dotted", "dump_config")


def __getattr__(name: str) -> Any:
    """``load_config``, ``parse_config``, ``set_dotted`` and ``dump_config``
    are :mod:`sphrun.loading`'s, imported on first use."""
    if name in _LOADING:
        import importlib

        return getattr(importlib.import_module(".loading", __package__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
