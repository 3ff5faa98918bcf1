"""Neighbour search on a uniform cell grid (paper sections IV-A and IV-E).

The engine walks this grid only to build a Verlet list (radius support + skin,
rebuilt once a particle has moved half the skin; see ``build_list`` in
engine_template.pyt); its pair loops then run over the list.

The domain is divided into cells no smaller than the search radius (the kernel
support 2h; in the engine, plus the list's skin), so all neighbours of a
particle lie in its own cell or the 3^D - 1 adjacent ones (5^D with half-size cells).
Particles are binned with a counting sort: one pass counts particles per cell,
a prefix sum gives each cell's first slot, a second pass writes the particle
indices in cell order.  The engine then reorders the particle arrays by this
order, so each cell's particles are contiguous in memory and the cells of a row
along x form one contiguous index range (:func:`row_span`; two where a periodic row wraps).  The sort is
stable, so the result does not depend on thread count.

:func:`neighbor_lists` walks the grid exactly as the engine's pair loops do and
:func:`brute_force_lists` checks every pair; tests assert they agree exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass
class Grid:
    """A cell grid over an axis-aligned box; ``ncell`` is padded to 3 entries."""

    lo: np.ndarray        # (D,)
    inv_cell: np.ndarray  # (D,) 1 / cell size
    ncell: np.ndarray     # (4,) int64: cells per axis (1 for unused axes), then the reach R

    @property
    def reach(self) -> int:
        """Neighbours lie within R cells along each axis (cells >= support / R)."""
        return int(self.ncell[3])

    @property
    def total(self) -> int:
        return int(np.prod(self.ncell[:3]))


def make_grid(lo, hi, radius: float, max_cells: int | None = None, reach: int = 1, periodic=None) -> Grid:
    """Grid over [lo, hi] with cells at least ``radius / reach`` wide.

    ``reach = 1`` is the paper's grid (cells of the support 2h, 3^D cells
    searched); ``reach = 2`` uses cells of h and searches 5^D of them, which
    visits fewer candidate pairs per neighbour in 2D and 3D.  ``max_cells``
    bounds memory for large, sparse domains: the grid is coarsened (cells grow,
    correctness is kept) until it holds at most that many cells.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    dim = lo.size
    n = np.maximum(1, np.floor((hi - lo) * reach / radius)).astype(np.int64)
    if max_cells is not None:
        while np.prod(n) > max_cells:
            n = np.maximum(1, n // 2)
    for k, per in enumerate(periodic or []):
        if per and n[k] < 2 * reach + 1:
            raise ValueError(f"periodic axis {k} has {n[k]} cells; it needs at least {2 * reach + 1}")
    ncell = np.ones(4, dtype=np.int64)
    ncell[:dim] = n
    ncell[3] = reach
    inv_cell = n / (hi - lo)
    return Grid(lo=lo, inv_cell=inv_cell.astype(np.float64), ncell=ncell)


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
    """Separation ``d`` along an axis of period ``length`` mapped to [-L/2, L/2)."""
    if periodic:
        return d - length * math.floor(d / length + 0.5)
    return d


@njit(cache=True)
def _walk(xs, cell_of, cell_start, ncell, radius2, starts, out, per, length):
    """Visit each particle's candidate neighbours as the engine does.

    With an empty ``out`` it writes each particle's neighbour count into
    ``starts[i]``; otherwise it writes the neighbours of i from ``out[starts[i]]``.
    """
    n = xs.shape[0]
    dim = xs.shape[1]
    oyr = ncell[3] if dim >= 2 else 0
    ozr = ncell[3] if dim >= 3 else 0
    write = out.shape[0] > 0
    for i in range(n):
        k = 0
        cx, cy, cz = cell_coords(cell_of[i], ncell)
        for oz in range(-ozr, ozr + 1):
            for oy in range(-oyr, oyr + 1):
                j0, j1, j2, j3 = row_span(cx, cy + oy, cz + oz, ncell, cell_start, per[0], per[1], per[2])
                for jj in range(j0, j1 + j3 - j2):
                    j = jj if jj < j1 else jj - j1 + j2
                    if j == i:
                        continue
                    r2 = 0.0
                    for d in range(dim):
                        dx = nearest_image(xs[i, d] - xs[j, d], length[d], per[d])
                        r2 += dx * dx
                    if r2 < radius2:
                        if write:
                            out[starts[i] + k] = j
                        k += 1
        if not write:
            starts[i] = k


def sort_by_cell(x: np.ndarray, grid: Grid):
    """Return (order, cell_of_sorted, cell_start) for positions ``x``."""
    n = x.shape[0]
    cell_of = np.empty(n, dtype=np.int64)
    cell_start = np.empty(grid.total + 1, dtype=np.int64)
    fill = np.empty(grid.total, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    bin_particles(np.ascontiguousarray(x, dtype=np.float64), grid.lo, grid.inv_cell, grid.ncell,
                  cell_of, cell_start, fill, order)
    return order, cell_of[order], cell_start


def periodic_flags(periodic, dim: int) -> np.ndarray:
    """Per-axis periodic flags padded to 3 entries."""
    per = np.zeros(3, dtype=np.bool_)
    per[:dim] = list(periodic or [False] * dim)
    return per


def neighbor_lists(x: np.ndarray, lo, hi, radius: float, max_cells: int | None = None,
                   reach: int = 1, periodic=None) -> list[set[int]]:
    """Neighbours (r < radius, excluding self) of each particle via the cell grid,
    walked exactly as the engine walks it.  Indices refer to the input order;
    ``periodic`` (per axis) wraps the box [lo, hi] along those axes."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError("x must have shape (N, D)")
    grid = make_grid(lo, hi, radius, max_cells, reach, periodic)
    per = periodic_flags(periodic, x.shape[1])
    length = np.ones(3)
    length[:x.shape[1]] = np.asarray(hi, float) - np.asarray(lo, float)
    order, cell_sorted, cell_start = sort_by_cell(x, grid)
    xs = x[order]
    n = x.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    _walk(xs, cell_sorted, cell_start, grid.ncell, radius * radius, counts, np.empty(0, np.int64), per, length)
    starts = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=starts[1:])
    out = np.empty(starts[-1], dtype=np.int64)
    _walk(xs, cell_sorted, cell_start, grid.ncell, radius * radius, starts, out, per, length)
    result: list[set[int]] = [set() for _ in range(n)]
    for i in range(n):
        result[order[i]] = {int(order[j]) for j in out[starts[i]:starts[i + 1]]}
    return result


def brute_force_lists(x: np.ndarray, radius: float, period=None) -> list[set[int]]:
    """Reference: all pairs with r < radius (O(N^2)); ``period`` (per axis, None or
    0 for open axes) applies the nearest-image convention."""
    x = np.asarray(x, dtype=np.float64)
    d2 = np.zeros((x.shape[0], x.shape[0]))
    for k in range(x.shape[1]):  # summed in the engine's order, so ties compare alike
        dk = x[:, None, k] - x[None, :, k]
        if period is not None and period[k]:
            dk = dk - period[k] * np.floor(dk / period[k] + 0.5)
        d2 = d2 + dk**2
    np.fill_diagonal(d2, np.inf)
    return [set(map(int, np.nonzero(row < radius * radius)[0])) for row in d2]
