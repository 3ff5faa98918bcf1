r"""Exact Sedov-Taylor point-blast solution in 2D (cylindrical) and 3D (spherical).

Sedov, "Similarity and Dimensional Methods in Mechanics" (1959), ch. IV, in the
closed form of Kamm & Timmes, "On efficient generation of numerically robust
Sedov solutions", LA-UR-07-2849 (2007), sects. 2-3, for a uniform ambient gas
(their w = 0) of density rho0 at zero pressure, energy E released at r = 0 at
t = 0, ideal gas gamma, geometry j = D (2 cylindrical, 3 spherical).

The shock is at R(t) = xi0 (E t^2 / rho0)^(1/(j+2)) and moves at
R' = 2 R / ((j+2) t); just behind it the strong-shock states are

    rho2 = (gamma+1)/(gamma-1) rho0,  u2 = 2 R' / (gamma+1),  p2 = 2 rho0 R'^2 / (gamma+1).

Inside, the flow is self-similar in xi = r/R, parametrised by V in (V0, V2]
(V0 = 2/(gamma (j+2)) at the centre, V2 = 4/((j+2)(gamma+1)) at the shock) with
(eqs. 33-47 at w = 0)

    x1 = a V,  x2 = b (c V - 1),  x3 = d (1 - e V),  x4 = b (1 - c V / gamma),
    a = (j+2)(gamma+1)/4,  b = (gamma+1)/(gamma-1),  c = (j+2) gamma / 2,
    d = (j+2)(gamma+1) / ((j+2)(gamma+1) - 2 (2 + j (gamma-1))),  e = (2 + j (gamma-1))/2,

    xi     = x1^(-alpha0) x2^(-alpha2) x3^(-alpha1),
    u/u2   = x1 xi,
    rho/rho2 = x2^alpha3 x3^alpha4 x4^alpha5,
    p/p2   = x1^(alpha0 j) x3^(alpha4 - 2 alpha1) x4^(1 + alpha5),

    alpha0 = 2/(j+2),  alpha2 = -(gamma-1)/(2 (gamma-1) + j),
    alpha1 = (j+2) gamma / (2 + j (gamma-1)) [2 j (2-gamma) / (gamma (j+2)^2) - alpha2],
    alpha3 = j / (2 (gamma-1) + j),  alpha4 = alpha1 (j+2) / (2-gamma),
    alpha5 = -2 / (2-gamma).

All four x are 1 at the shock (V = V2).  The constant xi0 is fixed by the
energy: E = int_0^R (rho u^2/2 + p/(gamma-1)) s_j r^(j-1) dr, s_2 = 2 pi,
s_3 = 4 pi, which with the profiles above is

    xi0^-(j+2) = s_j (2/(j+2))^2 int_0^1 [b (2/(gamma+1))^2 (rho/rho2)(u/u2)^2 / 2
                                          + 2 (p/p2) / ((gamma+1)(gamma-1))] xi^(j-1) dxi,

integrated here on a table of V graded towards the centre (Kamm & Timmes
tabulate xi0 = 1.00402 for j = 2, gamma = 1.4 and 1.15167 for j = 3,
gamma = 5/3; the test suite checks both).  Only their "standard" family is
solved: V2 < V* = 2/(j (gamma-1) + 2), i.e. gamma < 2 here with the ambient
pressure neglected (gamma = 2 is their removable singularity w = w3, larger
gamma opens a vacuum at the centre); other gammas are refused.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import SphrunError

_TABLE = 20001   # V nodes from the centre to the shock


class SedovSolution:
    """The similarity solution for ``dimension`` 2 or 3 and ratio of specific heats
    ``gamma`` (1 < gamma < 2): :attr:`xi0`, :meth:`shock_radius` and
    :meth:`profile` (density, radial velocity, pressure at radii r)."""

    def __init__(self, dimension: int, gamma: float):
        j = int(dimension)
        if j not in (2, 3):
            raise SphrunError(f"the Sedov solution is for 2D or 3D, not {dimension}D")
        if not 1.0 < gamma < 2.0:
            raise SphrunError(f"the Sedov solution here needs 1 < gamma < 2 (its standard family), "
                              f"not gamma {gamma:g}")
        g = float(gamma)
        self.dimension, self.gamma = j, g
        jw = j + 2.0
        a = jw * (g + 1.0) / 4.0
        b = (g + 1.0) / (g - 1.0)
        c = jw * g / 2.0
        d = jw * (g + 1.0) / (jw * (g + 1.0) - 2.0 * (2.0 + j * (g - 1.0)))
        e = (2.0 + j * (g - 1.0)) / 2.0
        a0 = 2.0 / jw
        a2 = -(g - 1.0) / (2.0 * (g - 1.0) + j)
        a1 = jw * g / (2.0 + j * (g - 1.0)) * (2.0 * j * (2.0 - g) / (g * jw * jw) - a2)
        a3 = j / (2.0 * (g - 1.0) + j)
        a4 = a1 * jw / (2.0 - g)
        a5 = -2.0 / (2.0 - g)
        v0, v2 = 2.0 / (g * jw), 4.0 / (jw * (g + 1.0))
        # V = V0 + (V2 - V0) t, graded geometrically towards both ends: off the
        # centre xi ~ (V - V0)^(-alpha2) rises steeply (x2 = b c (V2 - V0) t, as
        # c V0 = 1, keeps t down to 1e-250, xi ~ 1e-20), and behind the shock the
        # profiles fall steeply
        t = np.unique(np.concatenate((np.geomspace(1e-250, 1e-60, 1000), np.geomspace(1e-60, 0.5, _TABLE),
                                      1.0 - np.geomspace(1e-15, 0.5, _TABLE))))
        v = v0 + (v2 - v0) * t
        x1, x3, x4 = a * v, d * (1.0 - e * v), b * (1.0 - c * v / g)
        x2 = b * c * (v2 - v0) * t
        xi = x1 ** (-a0) * x2 ** (-a2) * x3 ** (-a1)
        order = np.argsort(xi)
        self._xi = xi[order]
        self._rho = (x2 ** a3 * x3 ** a4 * x4 ** a5)[order]
        self._u = (x1 * xi)[order]
        self._p = (x1 ** (a0 * j) * x3 ** (a4 - 2.0 * a1) * x4 ** (1.0 + a5))[order]
        sj = 2.0 * math.pi if j == 2 else 4.0 * math.pi
        dens = (0.5 * b * (2.0 / (g + 1.0)) ** 2 * self._rho * self._u ** 2
                + 2.0 * self._p / ((g + 1.0) * (g - 1.0))) * self._xi ** (j - 1)
        integral = float(np.sum(0.5 * (dens[1:] + dens[:-1]) * np.diff(self._xi)))
        self.xi0 = (sj * (2.0 / jw) ** 2 * integral) ** (-1.0 / jw)

    def shock_radius(self, energy: float, time: float, rho0: float) -> float:
        """R = xi0 (E t^2 / rho0)^(1/(D+2))."""
        return self.xi0 * (energy * time * time / rho0) ** (1.0 / (self.dimension + 2.0))

    def profile(self, r, energy: float, time: float, rho0: float):
        """(density, radial velocity, pressure) at radii ``r`` at ``time``: the
        self-similar states inside the shock, the ambient gas at rest (zero
        pressure) outside."""
        r = np.asarray(r, dtype=float)
        radius = self.shock_radius(energy, time, rho0)
        g = self.gamma
        rdot = 2.0 * radius / ((self.dimension + 2.0) * time)
        xi = r / radius
        inside = xi < 1.0
        rho = np.where(inside, (g + 1.0) / (g - 1.0) * rho0 * np.interp(xi, self._xi, self._rho), rho0)
        u = np.where(inside, 2.0 * rdot / (g + 1.0) * np.interp(xi, self._xi, self._u), 0.0)
        p = np.where(inside, 2.0 * rho0 * rdot ** 2 / (g + 1.0) * np.interp(xi, self._xi, self._p), 0.0)
        return rho, u, p

    def binned_density(self, lo, hi, energy: float, time: float, rho0: float, samples: int = 2000):
        """The exact density averaged in the radial bins [lo[k], hi[k]) as equal-mass
        particles average it: each bin's mean of rho over its mass,
        int rho^2 dV / int rho dV (particles sample the mass, so a bin's particle
        mean weighs each part of it by its density)."""
        lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
        out = np.empty(lo.shape)
        for k in range(lo.size):
            r = np.linspace(lo.flat[k], hi.flat[k], samples)
            rho = self.profile(r, energy, time, rho0)[0]
            dv = r ** (self.dimension - 1)
            mass = np.trapezoid(rho * dv, r)
            out.flat[k] = np.trapezoid(rho * rho * dv, r) / mass if mass > 0.0 else 0.0
        return out
