"""Cubic B-spline kernel (paper eqs. 3-4): normalisation, gradient, compiled = reference."""

import math

import numpy as np
import pytest

from sphrun import kernels as K


def _radial_integral(dim, h):
    """int W dV over the support, by a fine radial quadrature (1D: 2 int_0^2h W dr)."""
    r = np.linspace(0.0, 2.0 * h, 200001)
    w = K.w(r, h, dim)
    shell = {1: 2.0 * np.ones_like(r), 2: 2.0 * math.pi * r, 3: 4.0 * math.pi * r**2}[dim]
    return np.trapezoid(w * shell, r)


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("h", [0.013, 1.0, 7.5])
def test_kernel_integrates_to_one(dim, h):
    assert _radial_integral(dim, h) == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_gradient_is_derivative_of_kernel(dim):
    h = 0.37
    r = np.linspace(1e-3, 2.2 * h, 997)
    eps = 1e-6
    fd = (K.w(r + eps, h, dim) - K.w(r - eps, h, dim)) / (2 * eps)
    assert np.allclose(K.dwdr(r, h, dim), fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_kernel_positive_compact_and_smooth_at_the_joins(dim):
    h = 1.0
    r = np.linspace(0, 3, 3001)
    w = K.w(r, h, dim)
    assert np.all(w >= 0)
    assert np.all(w[r > 2 * h] == 0)
    # continuity of W and dW/dr at s = 1 and s = 2
    for s in (1.0, 2.0):
        assert K.w(s - 1e-9, h, dim) == pytest.approx(K.w(s + 1e-9, h, dim), abs=1e-8)
        assert K.dwdr(s - 1e-9, h, dim) == pytest.approx(K.dwdr(s + 1e-9, h, dim), abs=1e-8)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_lattice_sums(dim):
    """On a regular lattice, sum_j W_ij V_j ~ 1 and sum_j grad W_ij V_j = 0 (symmetry)."""
    dx = 0.1
    h = 1.3 * dx
    k = np.arange(-4, 5)
    grid = np.stack(np.meshgrid(*[k * dx] * dim, indexing="ij"), -1).reshape(-1, dim)
    r = np.linalg.norm(grid, axis=1)
    total = np.sum(K.w(r, h, dim)) * dx**dim
    assert total == pytest.approx(1.0, abs=0.01)
    nz = r > 0
    grad = (K.dwdr(r[nz], h, dim) / r[nz])[:, None] * grid[nz]
    assert np.abs(grad.sum(axis=0)).max() * dx**dim < 1e-12


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_compiled_kernel_matches_reference(dim):
    h = 0.2
    wn = K.sigma(dim) / h**dim
    gn = K.sigma(dim) / h ** (dim + 1)
    for r in np.linspace(0, 0.5, 101):
        assert K.cubic_w(r / h, wn) == pytest.approx(float(K.w(r, h, dim)), rel=1e-14, abs=1e-300)
        assert K.cubic_dwdr(r / h, gn) == pytest.approx(float(K.dwdr(r, h, dim)), rel=1e-14, abs=1e-300)


def test_sigma_values():
    assert K.sigma(1) == pytest.approx(2 / 3)
    assert K.sigma(2) == pytest.approx(10 / (7 * math.pi))
    assert K.sigma(3) == pytest.approx(1 / math.pi)
    with pytest.raises(ValueError):
        K.sigma(4)
