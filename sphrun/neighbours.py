"""Neighbour grid set-up and reference neighbour searches.

:func:`make_grid` sizes the uniform cell grid the engine walks to build its
Verlet list (the compiled binning and row walk are in
:mod:`sphrun.engine.grid`, the list in ``build_list`` of
:mod:`sphrun.engine.body`).  :func:`neighbour_lists` walks the grid exactly as
the engine does and :func:`brute_force_lists` checks every pair; tests assert
they agree exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .engine.grid import bin_particles, cell_coords, nearest_image, row_span  # noqa: F401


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


def neighbour_lists(x: np.ndarray, lo, hi, radius: float, max_cells: int | None = None,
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
