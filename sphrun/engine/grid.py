"""The cell grid as the engine walks it (paper sections IV-A and IV-E).

The domain is divided into cells no smaller than the search radius divided by
the reach R (the kernel support 2h plus the neighbour list's skin), so all
neighbours of a particle lie within R cells of its own along each axis.
Particles are binned with a counting sort: one pass counts particles per cell,
a prefix sum gives each cell's first slot, a second pass writes the particle
indices in cell order.  The engine then reorders the particle arrays by this
order, so each cell's particles are contiguous in memory and the cells of a row
along x form one contiguous index range (:func:`row_span`; two where a periodic
row wraps).  The sort is stable, so the result does not depend on thread count.

The grid itself (cell sizes, counts) is set up by :func:`sphrun.neighbours.make_grid`.
"""

import numpy as np
from numba import njit


@njit(cache=True)
def bin_particles(x, lo, inv_cell, ncell, cell_of, cell_start, fill, order):
    """Counting sort of particles into cells.

    Writes ``cell_of[i]`` (linear cell index, x fastest), ``cell_start`` (size
    ncells + 1, first sorted slot of each cell) and ``order`` (the particle at
    each sorted slot).  Positions outside the grid are clamped to the edge cells.
    ``fill`` is scratch of size ncells.
    """
    n = x.shape[0]
    dim = x.shape[1]
    nc = cell_start.shape[0] - 1
    for c in range(nc + 1):
        cell_start[c] = 0
    for i in range(n):
        c = 0
        stride = 1
        for k in range(dim):
            f = (x[i, k] - lo[k]) * inv_cell[k]
            if f < 0.0 or f != f:
                ck = 0
            elif f >= ncell[k]:
                ck = ncell[k] - 1
            else:
                ck = int(f)
            c += ck * stride
            stride *= ncell[k]
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(nc):
        cell_start[c + 1] += cell_start[c]
    for c in range(nc):
        fill[c] = cell_start[c]
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1


@njit(cache=True, inline="always")
def cell_coords(c, ncell):
    """(cx, cy, cz) of linear cell index c (x fastest).  The grid walks call this
    once per particle: integer division is slow, and doing it for each of the
    5^3 rows searched in 3D cost a fifth of a step."""
    nx = ncell[0]
    nxy = nx * ncell[1]
    cz = c // nxy
    rest = c - cz * nxy
    cy = rest // nx
    return rest - cy * nx, cy, cz


@njit(cache=True, inline="always")
def _row_index(k, n, periodic):
    """Cell index k (up to n outside [0, n)) wrapped onto the n cells of a
    periodic axis; -1 where it lies off an open axis's grid."""
    if periodic:
        if k < 0:
            return k + n
        if k >= n:
            return k - n
        return k
    return k if 0 <= k < n else -1


@njit(cache=True, inline="always")
def row_span(cx, cy, cz, ncell, cell_start, px, py, pz):
    """Sorted index ranges of the cells cx-R .. cx+R (R = ncell[3]) of the row
    (cy, cz) (which may lie up to R cells outside the grid), on a grid that may
    be periodic along each axis (px, py, pz): [j0, j1) and [j2, j3), the second
    empty unless a periodic row wraps around; empty where the row lies outside a
    non-periodic grid.  A periodic axis needs at least 2R + 1 cells, so no cell
    is visited twice."""
    nx = ncell[0]
    ny = ncell[1]
    r = ncell[3]
    cy = _row_index(cy, ny, py)
    cz = _row_index(cz, ncell[2], pz)
    if cy < 0 or cz < 0:
        return 0, 0, 0, 0
    base = nx * (cy + ny * cz)
    if px and cx - r < 0:
        return cell_start[base], cell_start[base + cx + r + 1], cell_start[base + nx + cx - r], \
            cell_start[base + nx]
    if px and cx + r >= nx:
        return cell_start[base + cx - r], cell_start[base + nx], cell_start[base], \
            cell_start[base + cx + r - nx + 1]
    x0 = cx - r if cx >= r else 0
    x1 = cx + r if cx + r < nx else nx - 1
    return cell_start[base + x0], cell_start[base + x1 + 1], 0, 0


@njit(cache=True, inline="always")
def nearest_image(d, length, periodic):
    """Separation ``d`` along an axis of period ``length`` mapped to [-L/2, L/2).
    np.floor keeps d's type (math.floor returns an integer: a round trip through
    int64 per pair, and a float32 d would come back as float64)."""
    if periodic:
        return d - length * np.floor(d / length + 0.5)
    return d
