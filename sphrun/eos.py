"""Equation-of-state helpers outside the compiled engine: the inverse Tait EOS
and the exact hydrostatic Tait column (formulas in :mod:`sphrun.engine.eos`,
which also holds the compiled pressure, sound-speed and energy functions)."""

from __future__ import annotations

import numpy as np

from .engine.eos import (IDEAL_GAS, TAIT, ideal_gas_pressure, ideal_gas_sound_speed,  # noqa: F401
                         tait_energy, tait_pressure, tait_pressure_and_sound_speed, tait_sound_speed)


def tait_density(p: float, rho0: float, p0: float, gamma: float) -> float:
    """Invert the Tait EOS: the density at which the pressure is ``p``."""
    return rho0 * (p / p0 + 1.0) ** (1.0 / gamma)


def tait_hydrostatic_pressure(depth, rho0: float, p0: float, gamma: float, g: float):
    """Exact hydrostatic Tait pressure at ``depth`` below a free surface where p = 0
    (formula in the docstring of :mod:`sphrun.engine.eos`; ``g`` is the magnitude of gravity)."""
    depth = np.asarray(depth, dtype=float)
    if gamma == 1.0:
        return p0 * np.expm1(rho0 * g * depth / p0)
    k = (gamma - 1.0) / gamma
    return p0 * ((1.0 + k * rho0 * g * depth / p0) ** (1.0 / k) - 1.0)
