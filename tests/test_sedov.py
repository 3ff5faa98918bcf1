"""Exact Sedov-Taylor solution (sphrun.sedov) against Kamm & Timmes' published
constants, the strong-shock jump, and the conservation of mass and energy its
profiles must obey."""

import math

import numpy as np
import pytest

from sphrun.errors import SphrunError
from sphrun.sedov import SedovSolution
from sphrun.validation import SEDOV_XI0


@pytest.mark.parametrize("case", sorted(SEDOV_XI0))
def test_xi0_from_the_energy_integral_is_the_published_constant(case):
    """xi0 from the energy integral against Kamm & Timmes (2007), 1.00402 (2D, gamma
    1.4) and 1.15167 (3D, gamma 5/3), to the digits they give: half a unit of the
    last, 5e-6 relative (the integral gives 1.004021 and 1.151666, and moves by
    under 3e-7 from 20,000 to 200,000 nodes)."""
    d, gamma = case
    assert SedovSolution(d, gamma).xi0 == pytest.approx(SEDOV_XI0[case], rel=5e-6)


def test_spherical_gamma_1_4_is_taylors_constant():
    """Taylor (1950) and Sedov's spherical blast in air: xi0 = 1.033 (3 digits)."""
    assert SedovSolution(3, 1.4).xi0 == pytest.approx(1.033, abs=5e-4)


@pytest.mark.parametrize("d, gamma", [(2, 1.4), (3, 5.0 / 3.0), (2, 1.2), (3, 1.3)])
def test_profiles_keep_the_swept_mass_and_the_energy_and_jump_as_a_strong_shock(d, gamma):
    """Inside the shock the gas holds exactly the ambient mass the shock swept up
    (to 1e-5) and the released energy E (to 1e-4: trapezoids over the profile
    table); just behind it the strong-shock states rho = (g+1)/(g-1) rho0,
    u = 2 R'/(g+1), p = 2 rho0 R'^2/(g+1)."""
    sol = SedovSolution(d, gamma)
    energy, t, rho0 = 2.0, 0.03, 1.5
    radius = sol.shock_radius(energy, t, rho0)
    assert radius == pytest.approx(sol.xi0 * (energy * t * t / rho0) ** (1.0 / (d + 2)), rel=1e-15)
    r = radius * np.concatenate((np.linspace(0.0, 0.99, 200001), 1.0 - np.geomspace(1e-9, 0.01, 20001)[::-1]))
    rho, u, p = sol.profile(r, energy, t, rho0)
    shell = 2.0 * math.pi * r if d == 2 else 4.0 * math.pi * r * r
    swept = rho0 * (math.pi * radius**2 if d == 2 else 4.0 / 3.0 * math.pi * radius**3)
    assert np.trapezoid(rho * shell, r) == pytest.approx(swept, rel=1e-5)
    assert np.trapezoid((0.5 * rho * u * u + p / (gamma - 1.0)) * shell, r) == pytest.approx(energy, rel=1e-4)
    rdot = 2.0 * radius / ((d + 2.0) * t)
    behind = sol.profile(radius * (1.0 - 1e-12), energy, t, rho0)
    ahead = sol.profile(radius * (1.0 + 1e-12), energy, t, rho0)
    assert [float(v) for v in behind] == pytest.approx(
        [(gamma + 1.0) / (gamma - 1.0) * rho0, 2.0 * rdot / (gamma + 1.0), 2.0 * rho0 * rdot**2 / (gamma + 1.0)],
        rel=1e-6)
    assert [float(v) for v in ahead] == [rho0, 0.0, 0.0]
    assert np.all(np.diff(rho[r < radius]) >= -1e-12)   # the density rises from the centre to the shock


def test_binned_density_weighs_by_mass():
    """A bin outside the shock is the ambient density; a bin across it lies between
    the volume mean and the peak, above the volume mean (particles sample mass)."""
    sol = SedovSolution(2, 1.4)
    radius = sol.shock_radius(1.0, 0.1, 1.0)
    out = sol.binned_density([radius * 1.1], [radius * 1.2], 1.0, 0.1, 1.0)
    assert out[0] == pytest.approx(1.0, rel=1e-12)
    lo, hi = radius - 0.01, radius
    r = np.linspace(lo, hi, 100001)
    rho = sol.profile(r, 1.0, 0.1, 1.0)[0]
    volume_mean = np.trapezoid(rho * r, r) / np.trapezoid(r, r)
    got = sol.binned_density([lo], [hi], 1.0, 0.1, 1.0)[0]
    assert volume_mean < got < 6.0
    assert got == pytest.approx(np.trapezoid(rho * rho * r, r) / np.trapezoid(rho * r, r), rel=1e-3)


@pytest.mark.parametrize("d, gamma, words", [(1, 1.4, "2D or 3D"), (2, 2.5, "1 < gamma < 2"),
                                              (3, 1.0, "1 < gamma < 2")])
def test_outside_the_standard_family_is_refused(d, gamma, words):
    with pytest.raises(SphrunError, match=words):
        SedovSolution(d, gamma)
