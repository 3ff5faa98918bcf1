r"""Smoothing kernels.

Cubic B-spline (paper eqs. 3-4; Monaghan & Lattanzio 1985), support 2h, s = r/h:

.. math::

    W(r, h) = \frac{\sigma_D}{h^D}
    \begin{cases} 1 - \tfrac32 s^2 + \tfrac34 s^3 & 0 \le s \le 1 \\
                  \tfrac14 (2 - s)^3 & 1 < s \le 2 \\ 0 & s > 2 \end{cases}

    \frac{\partial W}{\partial r} = \frac{\sigma_D}{h^{D+1}}
    \begin{cases} -3 s + \tfrac94 s^2 & 0 \le s \le 1 \\
                  -\tfrac34 (2 - s)^2 & 1 < s \le 2 \\ 0 & s > 2 \end{cases}

with :math:`\sigma_1 = 2/3`, :math:`\sigma_2 = 10/(7\pi)`, :math:`\sigma_3 = 1/\pi`
(the paper gives only the 3D value).  The gradient with respect to particle i is
:math:`\nabla_i W_{ij} = \partial_r W \, \mathbf r_{ij} / r_{ij}`,
:math:`\mathbf r_{ij} = \mathbf r_i - \mathbf r_j`.

Wendland C2 (Wendland 1995; Dehnen & Aly 2012, MNRAS 425, which shows it has
no pairing instability), support 2h, q = r/h, t = 1 - q/2:

.. math::

    W = \frac{\sigma_D}{h^D} t^4 (2q + 1) \;(D = 2, 3), \qquad
    W = \frac{\sigma_1}{h} t^3 (\tfrac32 q + 1) \;(D = 1),

    \frac{1}{r}\frac{\partial W}{\partial r} = -5 \frac{\sigma_D}{h^{D+2}} t^3 \;(D = 2, 3), \qquad
    -3 \frac{\sigma_1}{h^3} t^2 \;(D = 1),

with :math:`\sigma_1 = 5/8`, :math:`\sigma_2 = 7/(4\pi)`, :math:`\sigma_3 = 21/(16\pi)`.
The cubic spline's gradient falls to zero as r -> 0, so particles closer than
2h/3 attract ("pairing" under compression or shear); the Wendland gradient
does not, which is why flows with strong strain (Taylor-Green) need it.

The compiled functions take ``q = r/h`` and the prefactors ``sigma/h^D`` and
``sigma/h^(D+1)`` so they are dimension-agnostic.
"""

from __future__ import annotations

import math

from numba import njit

SUPPORT = 2.0  # kernel support radius in units of h

CUBIC_SPLINE = 0
WENDLAND_C2 = 1
KERNELS = {"cubic_spline": CUBIC_SPLINE, "wendland_c2": WENDLAND_C2}

_SIGMA = {
    CUBIC_SPLINE: {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi},
    WENDLAND_C2: {1: 5.0 / 8.0, 2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)},
}


def sigma(dim: int, kind: int = CUBIC_SPLINE) -> float:
    """Normalisation constant sigma_D of a kernel (cubic spline by default)."""
    try:
        return _SIGMA[kind][dim]
    except KeyError:
        raise ValueError(f"dimension must be 1, 2 or 3 and kind a known kernel, got {dim}, {kind}") from None


def kernel_shape(q: float, dim: int, kind: int) -> float:
    """W h^D / sigma at q = r/h (the kernel's shape, plain Python, for parameters)."""
    return float(cubic_w(q, 1.0) if kind == CUBIC_SPLINE else wendland_w(q, 1.0, dim))


@njit(cache=True, inline="always")
def cubic_w(q, w_norm):
    """W at q = r/h; ``w_norm = sigma / h^D``."""
    if q <= 1.0:
        return w_norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    if q <= 2.0:
        t = 2.0 - q
        return w_norm * 0.25 * t * t * t
    return 0.0


@njit(cache=True, inline="always")
def cubic_dwdr(q, g_norm):
    """dW/dr at q = r/h; ``g_norm = sigma / h^(D+1)``."""
    if q <= 1.0:
        return g_norm * (-3.0 * q + 2.25 * q * q)
    if q <= 2.0:
        t = 2.0 - q
        return -g_norm * 0.75 * t * t
    return 0.0


@njit(cache=True, inline="always")
def cubic_dwdr_over_r(q, r, g_norm, hinv):
    """(dW/dr) / r, so that grad_i W_ij = this * r_ij; no division inside s <= 1,
    where (dW/dr)/r = sigma/h^(D+2) (-3 + 9/4 s)."""
    if q <= 1.0:
        return g_norm * hinv * (-3.0 + 2.25 * q)
    if q <= 2.0:
        t = 2.0 - q
        return -g_norm * 0.75 * t * t / r
    return 0.0


@njit(cache=True, inline="always")
def cubic_dwdr_over_r_select(q, rinv, g_norm, hinv):
    """(dW/dr) / r for 0 <= q < 2 given 1/r, both pieces computed and one
    selected: no branch to mispredict where neighbours sit at random distances."""
    t = 2.0 - q
    inner = g_norm * hinv * (-3.0 + 2.25 * q)
    outer = -0.75 * g_norm * t * t * rinv
    return inner if q <= 1.0 else outer


@njit(cache=True, inline="always")
def wendland_w(q, w_norm, dim):
    """Wendland C2 W at q = r/h; ``w_norm = sigma / h^D``."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    if dim == 1:
        return w_norm * t * t * t * (1.5 * q + 1.0)
    return w_norm * t * t * t * t * (2.0 * q + 1.0)


@njit(cache=True, inline="always")
def wendland_dwdr_over_r(q, r, g_norm, hinv, dim):
    """Wendland C2 (dW/dr) / r (no division anywhere)."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    if dim == 1:
        return -3.0 * g_norm * hinv * t * t
    return -5.0 * g_norm * hinv * t * t * t


@njit(cache=True, inline="always")
def wendland_dwdr_over_r_in_support(q, g_norm, hinv, dim):
    """Wendland C2 (dW/dr) / r for q < 2, without the branch on q (the caller
    masks pairs beyond the support)."""
    t = 1.0 - 0.5 * q
    if dim == 1:
        return -3.0 * g_norm * hinv * t * t
    return -5.0 * g_norm * hinv * t * t * t

