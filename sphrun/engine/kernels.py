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

Quintic spline (Morris 1996, J. Comput. Phys. 127; the M6 B-spline) scaled to
the support 2h (its own h' = 2h/3, s = r/h' = 3q/2), and Wendland C4 and C6
(Wendland 1995; Dehnen & Aly 2012, table 1) with u = q/2: more neighbours, less
noise at the same h; their formulas are in the functions below.

The compiled functions take ``q = r/h`` and the prefactors ``sigma/h^D`` and
``sigma/h^(D+1)`` so they are dimension-agnostic.
"""

from __future__ import annotations

import math

from numba import njit

SUPPORT = 2.0  # kernel support radius in units of h

CUBIC_SPLINE = 0
WENDLAND_C2 = 1
QUINTIC_SPLINE = 2
WENDLAND_C4 = 3
WENDLAND_C6 = 4
KERNELS = {"cubic_spline": CUBIC_SPLINE, "wendland_c2": WENDLAND_C2, "quintic_spline": QUINTIC_SPLINE,
           "wendland_c4": WENDLAND_C4, "wendland_c6": WENDLAND_C6}

_SIGMA = {
    CUBIC_SPLINE: {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi},
    WENDLAND_C2: {1: 5.0 / 8.0, 2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)},
    # Morris 1996's 1/120, 7/(478 pi), 1/(120 pi) for support 3h', here h' = 2h/3: times 1.5^D
    QUINTIC_SPLINE: {1: 1.5 / 120.0, 2: 2.25 * 7.0 / (478.0 * math.pi), 3: 3.375 / (120.0 * math.pi)},
    # Dehnen & Aly 2012, table 1, for W = norm / H^D psi(r/H) with H = 2h: norm / 2^D
    WENDLAND_C4: {1: 3.0 / 4.0, 2: 9.0 / (4.0 * math.pi), 3: 495.0 / (256.0 * math.pi)},
    WENDLAND_C6: {1: 55.0 / 64.0, 2: 39.0 / (14.0 * math.pi), 3: 1365.0 / (512.0 * math.pi)},
}


def sigma(dim: int, kind: int = CUBIC_SPLINE) -> float:
    """Normalisation constant sigma_D of a kernel (cubic spline by default)."""
    try:
        return _SIGMA[kind][dim]
    except KeyError:
        raise ValueError(f"dimension must be 1, 2 or 3 and kind a known kernel, got {dim}, {kind}") from None


def kernel_shape(q: float, dim: int, kind: int) -> float:
    """W h^D / sigma at q = r/h (the kernel's shape, plain Python, for parameters)."""
    return float(kernel_w(q, 1.0, dim, kind))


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


@njit(cache=True, inline="always")
def quintic_w(q, w_norm):
    """Quintic spline (Morris 1996) on the support 2h, s = 3q/2:
    W = sigma/h^D ((3 - s)^5 - 6 (2 - s)^5 + 15 (1 - s)^5), each term where positive."""
    s = 1.5 * q
    if s < 1.0:  # the three terms expanded: 66 - 60 s^2 + 30 s^4 - 10 s^5 (no cancellation near 0)
        s2 = s * s
        return w_norm * (66.0 + s2 * (-60.0 + s2 * (30.0 - 10.0 * s)))
    if s >= 3.0:
        return 0.0
    t = 3.0 - s
    t2 = t * t
    w = t2 * t2 * t
    if s < 2.0:
        t = 2.0 - s
        t2 = t * t
        w -= 6.0 * t2 * t2 * t
    return w_norm * w


@njit(cache=True, inline="always")
def quintic_dwdr_over_r(q, r, g_norm, hinv):
    """Quintic spline (dW/dr) / r: dW/dr = -7.5 sigma/h^(D+1) ((3 - s)^4 - 6 (2 - s)^4 + 15 (1 - s)^4),
    for s < 1 expanded, s (24 - 24 s^2 + 10 s^3), so that the division by r is exact (1.5 / h)."""
    s = 1.5 * q
    if s < 1.0:
        return -11.25 * g_norm * hinv * (24.0 + s * s * (-24.0 + 10.0 * s))
    if s >= 3.0:
        return 0.0
    t = 3.0 - s
    t2 = t * t
    d = t2 * t2
    if s < 2.0:
        t = 2.0 - s
        t2 = t * t
        d -= 6.0 * t2 * t2
    return -7.5 * g_norm * d / r


@njit(cache=True, inline="always")
def wendland_c4_w(q, w_norm, dim):
    """Wendland C4 (Dehnen & Aly 2012), u = q/2: W = sigma/h^D (1 - u)^6 (1 + 6u + 35/3 u^2)
    in 2D/3D, (1 - u)^5 (1 + 5u + 8u^2) in 1D."""
    u = 0.5 * q
    if u >= 1.0:
        return 0.0
    t = 1.0 - u
    t2 = t * t
    if dim == 1:
        return w_norm * t2 * t2 * t * (1.0 + 5.0 * u + 8.0 * u * u)
    return w_norm * t2 * t2 * t2 * (1.0 + 6.0 * u + 35.0 / 3.0 * u * u)


@njit(cache=True, inline="always")
def wendland_c4_dwdr_over_r(q, g_norm, hinv, dim):
    """Wendland C4 (dW/dr) / r = sigma/h^(D+2) (psi'(u)/u) / 4: psi'/u = -56/3 (1 + 5u)(1 - u)^5
    in 2D/3D, -14 (1 + 4u)(1 - u)^4 in 1D (no division)."""
    u = 0.5 * q
    if u >= 1.0:
        return 0.0
    t = 1.0 - u
    t2 = t * t
    if dim == 1:
        return -3.5 * g_norm * hinv * (1.0 + 4.0 * u) * t2 * t2
    return -14.0 / 3.0 * g_norm * hinv * (1.0 + 5.0 * u) * t2 * t2 * t


@njit(cache=True, inline="always")
def wendland_c6_w(q, w_norm, dim):
    """Wendland C6 (Dehnen & Aly 2012), u = q/2: W = sigma/h^D (1 - u)^8 (1 + 8u + 25u^2 + 32u^3)
    in 2D/3D, (1 - u)^7 (1 + 7u + 19u^2 + 21u^3) in 1D."""
    u = 0.5 * q
    if u >= 1.0:
        return 0.0
    t = 1.0 - u
    t2 = t * t
    t4 = t2 * t2
    if dim == 1:
        return w_norm * t4 * t2 * t * (1.0 + u * (7.0 + u * (19.0 + 21.0 * u)))
    return w_norm * t4 * t4 * (1.0 + u * (8.0 + u * (25.0 + 32.0 * u)))


@njit(cache=True, inline="always")
def wendland_c6_dwdr_over_r(q, g_norm, hinv, dim):
    """Wendland C6 (dW/dr) / r = sigma/h^(D+2) (psi'(u)/u) / 4: psi'/u = -22 (1 + 7u + 16u^2)(1 - u)^7
    in 2D/3D, -6 (3 + 18u + 35u^2)(1 - u)^6 in 1D (no division)."""
    u = 0.5 * q
    if u >= 1.0:
        return 0.0
    t = 1.0 - u
    t2 = t * t
    t4 = t2 * t2
    if dim == 1:
        return -1.5 * g_norm * hinv * (3.0 + u * (18.0 + 35.0 * u)) * t4 * t2
    return -5.5 * g_norm * hinv * (1.0 + u * (7.0 + 16.0 * u)) * t4 * t2 * t


@njit(cache=True, inline="always")
def kernel_w(q, w_norm, dim, kind):
    """W at q = r/h of kernel ``kind`` (a compile-time constant in the engine: one branch left)."""
    if kind == WENDLAND_C2:
        return wendland_w(q, w_norm, dim)
    if kind == QUINTIC_SPLINE:
        return quintic_w(q, w_norm)
    if kind == WENDLAND_C4:
        return wendland_c4_w(q, w_norm, dim)
    if kind == WENDLAND_C6:
        return wendland_c6_w(q, w_norm, dim)
    return cubic_w(q, w_norm)


@njit(cache=True, inline="always")
def kernel_dwdr_over_r(q, r, g_norm, hinv, dim, kind):
    """(dW/dr) / r of kernel ``kind``: grad_i W_ij = this * r_ij."""
    if kind == WENDLAND_C2:
        return wendland_dwdr_over_r(q, r, g_norm, hinv, dim)
    if kind == QUINTIC_SPLINE:
        return quintic_dwdr_over_r(q, r, g_norm, hinv)
    if kind == WENDLAND_C4:
        return wendland_c4_dwdr_over_r(q, g_norm, hinv, dim)
    if kind == WENDLAND_C6:
        return wendland_c6_dwdr_over_r(q, g_norm, hinv, dim)
    return cubic_dwdr_over_r(q, r, g_norm, hinv)
