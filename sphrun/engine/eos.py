r"""Equations of state and sound speeds.

Ideal gas (paper eq. 10):  :math:`p = (\gamma - 1)\rho E`,
sound speed (paper eq. 18) :math:`c = \sqrt{\gamma p / \rho} = \sqrt{\gamma(\gamma-1)E}`.

Stiff gas / Tait (paper eq. 11; Monaghan 1994, "Simulating free surface flows
with SPH", J. Comput. Phys. 110):

.. math::  p = p_0\left[(\rho/\rho_0)^\gamma - 1\right],\qquad p_0 = \rho_0 c_0^2/\gamma,

and (not eq. 18, which holds only for the ideal gas)
:math:`c^2 = dp/d\rho = c_0^2 (\rho/\rho_0)^{\gamma - 1}`.

The hydrostatic column of a Tait fluid (:func:`sphrun.eos.tait_hydrostatic_pressure`)
follows from dp/dz = -rho(p) g with rho(p) the inverse of the EOS:

.. math::  p(d) = p_0\left[\left(1 + \frac{\gamma - 1}{\gamma}\frac{\rho_0 g d}{p_0}\right)^{\gamma/(\gamma - 1)} - 1\right]

at depth d below the free surface (p = 0 there); for gamma = 1 it is
:math:`p_0 (e^{\rho_0 g d / p_0} - 1)`, and for small d both reduce to the
linear profile :math:`\rho_0 g d`.

The Tait fluid stores elastic energy per unit mass
:math:`e(\rho) = \int_{\rho_0}^{\rho} p/\rho'^2 \, d\rho'`
(:func:`tait_energy`), which sphrun counts as the thermal energy of a Tait
scene without an energy equation so that total energy is meaningful.
"""

from __future__ import annotations

import math

from numba import njit

IDEAL_GAS = 0
TAIT = 1


@njit(cache=True, inline="always")
def ideal_gas_pressure(rho, e, gamma):
    """p = (gamma - 1) rho E (paper eq. 10)."""
    return (gamma - 1.0) * rho * e


@njit(cache=True, inline="always")
def ideal_gas_sound_speed(e, gamma):
    """c = sqrt(gamma p / rho) = sqrt(gamma (gamma - 1) E) (paper eq. 18), 0 for E < 0."""
    return math.sqrt(max(gamma * (gamma - 1.0) * e, 0.0))


@njit(cache=True, inline="always")
def tait_pressure(rho, rho0, p0, gamma):
    """p = p0 ((rho/rho0)^gamma - 1) (paper eq. 11; Monaghan 1994)."""
    return p0 * ((rho / rho0) ** gamma - 1.0)


@njit(cache=True, inline="always")
def tait_sound_speed(rho, rho0, c0, gamma):
    """c = sqrt(dp/drho) = c0 (rho/rho0)^((gamma - 1)/2)."""
    return c0 * (rho / rho0) ** (0.5 * (gamma - 1.0))


@njit(cache=True, inline="always")
def tait_pressure_and_sound_speed(rho, rho0, p0, c0, gamma):
    """Both at once; gamma = 7 (the usual choice) by multiplications instead of pow."""
    r = rho / rho0
    if gamma == 7.0:
        r3 = r * r * r
        return p0 * (r3 * r3 * r - 1.0), c0 * r3
    return p0 * (r**gamma - 1.0), c0 * r ** (0.5 * (gamma - 1.0))


@njit(cache=True, inline="always")
def tait_density_of_pressure(p, rho0, p0, inv_gamma):
    """The inverse of eq. 11, rho = rho0 (p/p0 + 1)^(1/gamma), for a pressure set
    from outside the EOS (boundary particles, mirror images).  A pressure at or
    below -p0 (no density has it) is held at -0.999 p0.  Returns (p as held, rho)."""
    if p <= -p0:
        p = -0.999 * p0
    return p, rho0 * (p / p0 + 1.0) ** inv_gamma


@njit(cache=True, inline="always")
def tait_energy(rho, rho0, p0, gamma):
    """Elastic energy per unit mass e(rho) = int_{rho0}^{rho} p/rho'^2 drho'."""
    r = rho / rho0
    if gamma == 1.0:
        first = p0 / rho0 * math.log(r)
    elif gamma == 7.0:  # the usual choice: r^6 by multiplications instead of pow
        r2 = r * r
        first = p0 / (6.0 * rho0) * (r2 * r2 * r2 - 1.0)
    else:
        first = p0 / ((gamma - 1.0) * rho0) * (r ** (gamma - 1.0) - 1.0)
    return first + p0 * (1.0 / rho - 1.0 / rho0)

