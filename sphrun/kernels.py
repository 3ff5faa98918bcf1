"""Smoothing kernels for analysis and tests: vectorised W and dW/dr.

The kernels themselves (formulas, normalisations, the compiled functions the
engine calls) are defined in :mod:`sphrun.engine.kernels`; the functions here
evaluate the same formulas on numpy arrays.
"""

from __future__ import annotations

import numpy as np

from .engine.kernels import (CUBIC_SPLINE, KERNELS, SUPPORT, WENDLAND_C2, cubic_dwdr,  # noqa: F401
                             cubic_dwdr_over_r, cubic_dwdr_over_r_select, cubic_w, sigma,
                             wendland_dwdr_over_r, wendland_dwdr_over_r_in_support, wendland_w)

def w(r: np.ndarray, h: float, dim: int, kind: int = CUBIC_SPLINE) -> np.ndarray:
    """Vectorised W(r, h) for analysis and tests."""
    q = np.asarray(r, dtype=float) / h
    s = sigma(dim, kind) / h**dim
    if kind == WENDLAND_C2:
        t = np.clip(1.0 - 0.5 * q, 0.0, None)
        return s * (t**3 * (1.5 * q + 1.0) if dim == 1 else t**4 * (2.0 * q + 1.0))
    out = np.where(q <= 1.0, 1.0 - 1.5 * q**2 + 0.75 * q**3, 0.25 * np.clip(2.0 - q, 0.0, None) ** 3)
    return s * out


def dwdr(r: np.ndarray, h: float, dim: int, kind: int = CUBIC_SPLINE) -> np.ndarray:
    """Vectorised dW/dr for analysis and tests."""
    q = np.asarray(r, dtype=float) / h
    s = sigma(dim, kind) / h ** (dim + 1)
    if kind == WENDLAND_C2:
        t = np.clip(1.0 - 0.5 * q, 0.0, None)
        return s * (-3.0 * q * t**2 if dim == 1 else -5.0 * q * t**3)
    out = np.where(q <= 1.0, -3.0 * q + 2.25 * q**2, -0.75 * np.clip(2.0 - q, 0.0, None) ** 2)
    return s * out
