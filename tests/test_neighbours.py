"""Cell-grid neighbour search (section IV-A/E) equals a brute-force search exactly."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from sphrun.neighbours import brute_force_lists, make_grid, neighbour_lists, sort_by_cell


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("n", [1, 2, 50, 400])
def test_random_clouds(dim, n):
    rng = np.random.default_rng(n + dim)
    x = rng.random((n, dim))
    assert neighbour_lists(x, [0.0] * dim, [1.0] * dim, 0.15) == brute_force_lists(x, 0.15)


@settings(max_examples=60, deadline=None)
@given(
    dim=st.integers(1, 3),
    data=st.data(),
    radius=st.sampled_from([0.05, 0.1, 0.25, 1.0, 3.0]),
)
def test_hypothesis_lattice_and_random_points(dim, data, radius):
    """Points on cell edges, duplicated points, clustered points, one cell for all."""
    n = data.draw(st.integers(1, 60))
    # coordinates on a coarse lattice (exactly on cell edges and at equal distances) or anywhere
    coords = data.draw(arrays(np.float64, (n, dim), elements=st.one_of(
        st.sampled_from([0.0, 0.05, 0.1, 0.25, 0.5, 1.0]),
        st.floats(0.0, 1.0, allow_nan=False, width=64))))
    got = neighbour_lists(coords, [0.0] * dim, [1.0] * dim, radius)
    assert got == brute_force_lists(coords, radius)


def test_counting_sort_is_stable_and_complete():
    rng = np.random.default_rng(0)
    x = rng.random((1000, 2))
    grid = make_grid([0, 0], [1, 1], 0.1)
    order, cells, start = sort_by_cell(x, grid)
    assert sorted(order) == list(range(1000))
    assert np.all(np.diff(cells) >= 0)
    # stable: within a cell, original indices increase
    for c in np.unique(cells):
        idx = order[cells == c]
        assert np.all(np.diff(idx) > 0)
    assert start[-1] == 1000


def test_grid_is_coarsened_for_sparse_domains_but_stays_exact():
    rng = np.random.default_rng(1)
    x = rng.random((30, 3))
    grid = make_grid([0, 0, 0], [1, 1, 1], 0.01, max_cells=1000)
    assert grid.total <= 1000 and np.all(1.0 / grid.inv_cell >= 0.01)
    assert neighbour_lists(x, [0] * 3, [1] * 3, 0.3, max_cells=1000) == brute_force_lists(x, 0.3)


@pytest.mark.parametrize("dim,reach", [(1, 1), (2, 1), (2, 2), (3, 1)])
def test_periodic_neighbours_match_nearest_image_brute_force(dim, reach):
    rng = np.random.default_rng(dim * 10 + reach)
    lo = np.zeros(dim)
    hi = np.array([1.0, 0.8, 0.9][:dim])
    x = lo + (hi - lo) * rng.random((300, dim))
    x[:5] = hi - 1e-12  # particles on the seam
    radius = 0.15
    per = [True] * dim
    if dim == 3:
        per[2] = False  # mixed: periodic in x and y only
    got = neighbour_lists(x, lo, hi, radius, reach=reach, periodic=per)
    want = brute_force_lists(x, radius, period=[(h - l) if p else 0 for l, h, p in zip(lo, hi, per)])
    assert got == want
    assert sum(map(len, got)) > sum(map(len, brute_force_lists(x, radius)))  # pairs across the seam exist
