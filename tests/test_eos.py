"""Equations of state (paper eqs. 10, 11) and their sound speeds."""

import math

import numpy as np
import pytest

from sphrun import eos


@pytest.mark.parametrize("gamma", [1.0, 1.4, 7.0])
@pytest.mark.parametrize("rho", [950.0, 1000.0, 1080.0])
def test_tait_sound_speed_is_sqrt_dp_drho(gamma, rho):
    rho0, c0 = 1000.0, 20.0
    p0 = rho0 * c0**2 / gamma
    eps = 1e-4
    dpdrho = (eos.tait_pressure(rho + eps, rho0, p0, gamma) - eos.tait_pressure(rho - eps, rho0, p0, gamma)) / (2 * eps)
    assert eos.tait_sound_speed(rho, rho0, c0, gamma) == pytest.approx(math.sqrt(dpdrho), rel=1e-7)


def test_tait_reference_state():
    assert eos.tait_pressure(1000.0, 1000.0, 5.7e4, 7.0) == 0.0
    assert eos.tait_sound_speed(1000.0, 1000.0, 20.0, 7.0) == 20.0


@pytest.mark.parametrize("gamma", [1.0, 1.4, 7.0])
def test_tait_energy_is_integral_of_p_over_rho2(gamma):
    rho0, p0 = 1000.0, 4e4
    rho = np.linspace(900, 1100, 11)
    eps = 1e-3
    for r in rho:
        de = (eos.tait_energy(r + eps, rho0, p0, gamma) - eos.tait_energy(r - eps, rho0, p0, gamma)) / (2 * eps)
        assert de == pytest.approx(eos.tait_pressure(r, rho0, p0, gamma) / r**2, rel=1e-6, abs=1e-9)
    assert eos.tait_energy(rho0, rho0, p0, gamma) == 0.0


def test_tait_density_inverts_pressure():
    rho0, p0, gamma = 1000.0, 5.7e4, 7.0
    for p in (-3e4, 0.0, 1e3, 2e5):
        assert eos.tait_pressure(eos.tait_density(p, rho0, p0, gamma), rho0, p0, gamma) == pytest.approx(p, abs=1e-6)


def test_ideal_gas():
    gamma, rho, e = 1.4, 0.125, 2.0
    p = eos.ideal_gas_pressure(rho, e, gamma)
    assert p == pytest.approx(0.4 * 0.125 * 2.0)
    assert eos.ideal_gas_sound_speed(e, gamma) == pytest.approx(math.sqrt(gamma * p / rho))


def test_inverse_tait_returns_the_density_of_a_pressure_and_holds_it_above_minus_p0():
    """The engine's inverse of eq. 11 (boundary particles, mirror images across
    gravity): tait_pressure of its density is the pressure given, to rounding; a
    pressure at or below -p0, which no density has, is held at -0.999 p0."""
    from sphrun.engine.eos import tait_density_of_pressure, tait_pressure

    rho0, p0, gamma = 1000.0, 1000.0 * 20.0**2 / 7.0, 7.0
    for p in (-0.5 * p0, 0.0, 123.4, 3.0 * p0):
        held, rho = tait_density_of_pressure(p, rho0, p0, 1.0 / gamma)
        assert held == p
        assert tait_pressure(rho, rho0, p0, gamma) == pytest.approx(p, rel=1e-12, abs=1e-9 * p0)
    for p in (-p0, -2.0 * p0):
        held, rho = tait_density_of_pressure(p, rho0, p0, 1.0 / gamma)
        assert held == -0.999 * p0 and rho == pytest.approx(rho0 * 0.001 ** (1.0 / gamma))
