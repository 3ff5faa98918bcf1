"""Smoothing kernels (cubic B-spline, paper eqs. 3-4; Wendland C2, C4, C6; the quintic spline),
every kernel in every dimension:
normalisation, gradient, compact support, lattice sums, compiled = reference."""

import math

import numpy as np
import pytest

from sphrun import kernels as K


KINDS = dict(K.KERNELS)
KERNEL_DIM = pytest.mark.parametrize("kind, dim", [(k, d) for k in KINDS.values() for d in (1, 2, 3)],
                                     ids=[f"{n}-{d}D" for n in KINDS for d in (1, 2, 3)])


def _radial_integral(dim, h, kind):
    """int W dV over the support, by a fine radial quadrature (1D: 2 int_0^2h W dr)."""
    r = np.linspace(0.0, 2.0 * h, 200001)
    w = K.w(r, h, dim, kind)
    shell = {1: 2.0 * np.ones_like(r), 2: 2.0 * math.pi * r, 3: 4.0 * math.pi * r**2}[dim]
    return np.trapezoid(w * shell, r)


@KERNEL_DIM
@pytest.mark.parametrize("h", [0.013, 1.0, 7.5])
def test_kernel_integrates_to_one(kind, dim, h):
    assert _radial_integral(dim, h, kind) == pytest.approx(1.0, abs=1e-8)


@KERNEL_DIM
def test_gradient_is_derivative_of_kernel(kind, dim):
    h = 0.37
    r = np.linspace(1e-3, 2.2 * h, 997)
    eps = 1e-6
    fd = (K.w(r + eps, h, dim, kind) - K.w(r - eps, h, dim, kind)) / (2 * eps)
    assert np.allclose(K.dwdr(r, h, dim, kind), fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@KERNEL_DIM
def test_kernel_positive_compact_and_smooth_at_the_joins(kind, dim):
    h = 1.0
    r = np.linspace(0, 3, 3001)
    w = K.w(r, h, dim, kind)
    assert np.all(w >= 0)
    assert np.all(w[r > 2 * h] == 0)
    # continuity of W and dW/dr at the cubic spline's join s = 1 and at the support's edge s = 2
    for s in (1.0, 2.0):
        assert K.w(s - 1e-9, h, dim, kind) == pytest.approx(K.w(s + 1e-9, h, dim, kind), abs=1e-8)
        assert K.dwdr(s - 1e-9, h, dim, kind) == pytest.approx(K.dwdr(s + 1e-9, h, dim, kind), abs=1e-8)


@KERNEL_DIM
def test_lattice_sums(kind, dim):
    """On a regular lattice, sum_j W_ij V_j ~ 1 and sum_j grad W_ij V_j = 0 (symmetry),
    at the smoothing lengths the shipped configs use with each kernel (hdx 1.3 and 2)."""
    dx = 0.1
    h = (1.3 if kind == K.CUBIC_SPLINE else 2.0) * dx
    k = np.arange(-5, 6)
    grid = np.stack(np.meshgrid(*[k * dx] * dim, indexing="ij"), -1).reshape(-1, dim)
    r = np.linalg.norm(grid, axis=1)
    total = np.sum(K.w(r, h, dim, kind)) * dx**dim
    assert total == pytest.approx(1.0, abs=0.01)
    nz = r > 0
    grad = (K.dwdr(r[nz], h, dim, kind) / r[nz])[:, None] * grid[nz]
    assert np.abs(grad.sum(axis=0)).max() * dx**dim < 1e-12


@KERNEL_DIM
def test_compiled_kernel_matches_reference(kind, dim):
    """Every compiled form the engine calls (W, dW/dr, (dW/dr)/r with and without the
    branch on the support) equals the vectorised formula."""
    h = 0.2
    hinv = 1.0 / h
    wn = K.sigma(dim, kind) / h**dim
    gn = K.sigma(dim, kind) / h ** (dim + 1)
    for r in np.linspace(1e-4, 0.5, 101):
        q = r / h
        w_ref, dw_ref = float(K.w(r, h, dim, kind)), float(K.dwdr(r, h, dim, kind))
        if kind == K.CUBIC_SPLINE:
            w, fr = K.cubic_w(q, wn), K.cubic_dwdr_over_r(q, r, gn, hinv)
            assert K.cubic_dwdr(q, gn) == pytest.approx(dw_ref, rel=1e-14, abs=1e-300)
            if q < 2.0:
                assert K.cubic_dwdr_over_r_select(q, 1.0 / r, gn, hinv) * r == pytest.approx(dw_ref, rel=1e-13)
        elif kind == K.WENDLAND_C2:
            w, fr = K.wendland_w(q, wn, dim), K.wendland_dwdr_over_r(q, r, gn, hinv, dim)
            if q < 2.0:
                assert K.wendland_dwdr_over_r_in_support(q, gn, hinv, dim) * r == pytest.approx(dw_ref, rel=1e-13)
        else:  # the engine's dispatch for the other kernels
            w, fr = K.kernel_w(q, wn, dim, kind), K.kernel_dwdr_over_r(q, r, gn, hinv, dim, kind)
        assert w == pytest.approx(w_ref, rel=1e-14, abs=1e-300)
        assert fr * r == pytest.approx(dw_ref, rel=1e-13, abs=1e-300)


def test_sigma_values():
    assert K.sigma(1) == pytest.approx(2 / 3)
    assert K.sigma(2) == pytest.approx(10 / (7 * math.pi))
    assert K.sigma(3) == pytest.approx(1 / math.pi)
    assert K.sigma(2, K.WENDLAND_C2) == pytest.approx(7 / (4 * math.pi))
    # Dehnen & Aly 2012's norms for the support H = 2h, over 2^D; Morris 1996's quintic times 1.5^D
    assert K.sigma(3, K.WENDLAND_C4) * 8 == pytest.approx(495 / (32 * math.pi))
    assert K.sigma(2, K.WENDLAND_C6) * 4 == pytest.approx(78 / (7 * math.pi))
    assert K.sigma(3, K.QUINTIC_SPLINE) / 1.5**3 == pytest.approx(1 / (120 * math.pi))
    with pytest.raises(ValueError):
        K.sigma(4)
