"""Named containers of arrays the compiled engine takes.

numba compiles a ``NamedTuple`` of arrays into a struct whose fields are
resolved at compile time, so ``S.rho`` costs what ``S[2]`` did.  Arrays of a
term that is off have length 0 (see :data:`sphrun.engine.terms.ARRAYS`).

The serial orchestrators of :mod:`sphrun.engine.body` take these containers;
the parallel kernels take plain arrays, since numba loses ``prange`` writes
into arrays unpacked from a tuple argument.
"""

from typing import NamedTuple

import numpy as np


class State(NamedTuple):
    """Particle state, sorted by cell; double-buffered for the reorder."""

    x: np.ndarray      # (N, D) position
    v: np.ndarray      # (N, D) velocity (at the half step inside a step)
    rho: np.ndarray    # (N,) density
    E: np.ndarray      # (N,) thermal energy per unit mass (energy equation)
    T: np.ndarray      # (N,) temperature (buoyancy without an energy equation)
    m: np.ndarray      # (N,) mass
    ids: np.ndarray    # (N,) int64: original particle index (>= n_fluid: boundary particle)
    a: np.ndarray      # (N, D) acceleration
    drho: np.ndarray   # (N,) density rate (continuity)
    dE: np.ndarray     # (N,) energy rate (energy equation)
    cell: np.ndarray   # (N,) int64 linear cell index
    al: np.ndarray     # (N,) artificial-viscosity alpha (viscosity switch)
    dal: np.ndarray    # (N,) its rate


class Scratch(NamedTuple):
    """Per-particle values recomputed every evaluation."""

    xo: np.ndarray     # (N, D) position before the drift (walls)
    vp: np.ndarray     # (N, D) predicted velocity (velocity-dependent terms)
    rhop: np.ndarray   # (N,) predicted (or summed) density
    Ep: np.ndarray     # (N,) predicted energy
    p: np.ndarray      # (N,) pressure
    c: np.ndarray      # (N,) sound speed
    pr: np.ndarray     # (N,) p / rho^2
    nnb: np.ndarray    # (N,) int32 neighbours within the support
    part: np.ndarray   # (blocks, N_PART) partial observables per reduction block
    ab: np.ndarray     # (N, D) transport-velocity acceleration (read by the next drift)
    gr: np.ndarray     # (N, D) renormalised density gradient (density diffusion of kind antuono)
    ds: np.ndarray     # (N, D) shifting velocity (read by the next drift)
    bn: np.ndarray     # (N, D) unit normal of each boundary particle, towards the fluid (0 for fluid)
    inwall: np.ndarray  # (N,) int32: per boundary particle, 1 + a fluid particle behind its face (0: none)
    hk: np.ndarray     # (N, 4) adaptive h: 1/h, sigma/h^D, sigma/h^(D+1), h
    om: np.ndarray     # (N,) grad-h correction Omega (smoothing lengths solved with the density)
    ze: np.ndarray     # (N,) pressure-energy grad-h coefficient: B_i of f_ij/P_i = A_i E_j - B_i/m_j
    dc: np.ndarray     # (N, 2) div u and |curl u| (Cullen & Dehnen switch)


class GridArrays(NamedTuple):
    """The cell grid (sphrun.neighbours.make_grid) and the counting sort's arrays."""

    lo: np.ndarray          # (D,) lower corner
    hi: np.ndarray          # (D,) upper corner (the domain check)
    inv_cell: np.ndarray    # (D,) 1 / cell size
    ncell: np.ndarray       # (4,) int64 cells per axis, then the reach R
    cell_start: np.ndarray  # (cells + 1,) first sorted slot of each cell
    fill: np.ndarray        # (cells,) scratch of the sort
    order: np.ndarray       # (N,) the particle at each sorted slot


class WallArrays(NamedTuple):
    """Walls as the collision code reads them (sphrun.boundaries.Walls)."""

    point: np.ndarray        # (W, D)
    normal: np.ndarray       # (W, D) unit, toward the fluid
    nvert: np.ndarray        # (W,) int64, 0 = infinite plane
    verts: np.ndarray        # (W, MAXV, D)
    restitution: np.ndarray  # (W,)
    friction: np.ndarray     # (W,)
    two_sided: np.ndarray    # (W,) int8
    solid: np.ndarray        # (W,) int64 closed convex obstacle of the wall, -1 if none
    exit_face: np.ndarray    # (W,) int8 a solid's face particles may be pushed out through
    mirror_point: np.ndarray   # (M, D) the mirror walls (planes, also among the W walls): a point
    mirror_normal: np.ndarray  # (M, D) and the unit normal toward the fluid
    image_map: np.ndarray      # (K, D, D) image k of a point x is A_k x + b_k: a reflection in one
    image_shift: np.ndarray    # (K, D) mirror wall, or in two or three perpendicular ones (a corner)
    image_walls: np.ndarray    # (K, 3) int64 the mirror walls of image k (-1: none)


class Pushes(NamedTuple):
    """Scripted pushes: acceleration inside a box over a time window."""

    lo: np.ndarray            # (K, D)
    hi: np.ndarray            # (K, D)
    t_start: np.ndarray       # (K,)
    t_end: np.ndarray         # (K,)
    acceleration: np.ndarray  # (K, D)
