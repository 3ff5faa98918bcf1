"""Smoothing kernels for analysis and tests: vectorised W and dW/dr.

The kernels themselves (formulas, normalisations, the compiled functions the
engine calls) are defined in :mod:`sphrun.engine.kernels`; the functions here
evaluate the same formulas on numpy arrays.
"""

from __future__ import annotations

import numpy as np

from .engine.kernels import (CUBIC_SPLINE, KERNELS, QUINTIC_SPLINE, SUPPORT, WENDLAND_C2,  # noqa: F401
                             WENDLAND_C4, WENDLAND_C6, cubic_dwdr, cubic_dwdr_over_r, cubic_dwdr_over_r_select,
                             cubic_w, kernel_dwdr_over_r, kernel_w, sigma, wendland_dwdr_over_r,
                             wendland_dwdr_over_r_in_support, wendland_w)


def _pos(t):
    return np.clip(t, 0.0, None)


def _shape(q: np.ndarray, dim: int, kind: int) -> tuple[np.ndarray, np.ndarray]:
    """(W h^D / sigma, dW/dr h^(D+1) / sigma) at q = r/h for the kernels beyond the cubic spline and C2."""
    if kind == QUINTIC_SPLINE:
        s = 1.5 * q
        inner = s < 1  # the three terms expanded there (no cancellation near 0)
        w = np.where(inner, 66 - 60 * s**2 + 30 * s**4 - 10 * s**5, _pos(3 - s) ** 5 - 6 * _pos(2 - s) ** 5)
        d = -7.5 * np.where(inner, 24 * s - 24 * s**3 + 10 * s**4, _pos(3 - s) ** 4 - 6 * _pos(2 - s) ** 4)
        return w, d
    u = 0.5 * q
    t = _pos(1 - u)
    if kind == WENDLAND_C4:
        if dim == 1:
            return t**5 * (1 + 5 * u + 8 * u**2), -7.0 * u * t**4 * (1 + 4 * u)
        return t**6 * (1 + 6 * u + 35 / 3 * u**2), -28 / 3 * u * t**5 * (1 + 5 * u)
    if dim == 1:  # Wendland C6
        return t**7 * (1 + 7 * u + 19 * u**2 + 21 * u**3), -3.0 * u * t**6 * (3 + 18 * u + 35 * u**2)
    return t**8 * (1 + 8 * u + 25 * u**2 + 32 * u**3), -11.0 * u * t**7 * (1 + 7 * u + 16 * u**2)


def w(r: np.ndarray, h: float, dim: int, kind: int = CUBIC_SPLINE) -> np.ndarray:
    """Vectorised W(r, h) for analysis and tests."""
    q = np.asarray(r, dtype=float) / h
    s = sigma(dim, kind) / h**dim
    if kind == WENDLAND_C2:
        t = np.clip(1.0 - 0.5 * q, 0.0, None)
        return s * (t**3 * (1.5 * q + 1.0) if dim == 1 else t**4 * (2.0 * q + 1.0))
    if kind != CUBIC_SPLINE:
        return s * _shape(q, dim, kind)[0]
    out = np.where(q <= 1.0, 1.0 - 1.5 * q**2 + 0.75 * q**3, 0.25 * np.clip(2.0 - q, 0.0, None) ** 3)
    return s * out


def dwdr(r: np.ndarray, h: float, dim: int, kind: int = CUBIC_SPLINE) -> np.ndarray:
    """Vectorised dW/dr for analysis and tests."""
    q = np.asarray(r, dtype=float) / h
    s = sigma(dim, kind) / h ** (dim + 1)
    if kind == WENDLAND_C2:
        t = np.clip(1.0 - 0.5 * q, 0.0, None)
        return s * (-3.0 * q * t**2 if dim == 1 else -5.0 * q * t**3)
    if kind != CUBIC_SPLINE:
        return s * _shape(q, dim, kind)[1]
    out = np.where(q <= 1.0, -3.0 * q + 2.25 * q**2, -0.75 * np.clip(2.0 - q, 0.0, None) ** 2)
    return s * out
