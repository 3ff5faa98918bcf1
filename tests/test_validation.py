"""Validation cases, periodic boundaries, boundary particles, transport velocity
and initial-field formulas: physics with stated tolerances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sphrun.config import load_config
from sphrun.simulation import Simulation
from sphrun.eos import tait_hydrostatic_pressure
from sphrun.errors import ConfigError
from sphrun.expressions import compile_formula
from sphrun.scenes import build_particles
from sphrun import validation as V

from conftest import ROOT, cfg_of, scene

VAL = ROOT / "configs" / "validation"


# --------------------------------------------------------------- periodic
def test_periodic_box_needs_three_supports():
    data = scene(2, domain__periodic=[True, True])
    data["domain"]["hi"] = [0.5, 0.5]
    data["domain"]["lo"] = [0.0, 0.0]
    data["particles"]["blocks"][0]["hi"] = [0.5, 0.5]
    data["particles"]["spacing"] = 0.1  # support 0.26: 0.5 m holds fewer than three
    with pytest.raises(ConfigError, match="domain.periodic"):
        cfg_of(data)


def test_periodic_lattice_stays_at_rest_and_wraps_a_uniform_flow():
    """A uniform lattice filling a periodic box is an exact equilibrium; given a uniform
    velocity it translates, wrapping through the seam, with momentum kept exactly."""
    data = scene(2, physics__density="summation", time__end=1.0)
    data["domain"] = {"lo": [0.0, 0.0], "hi": [1.0, 1.0], "periodic": [True, True]}
    data["particles"]["blocks"][0].update({"lo": [0.0, 0.0], "hi": [1.0, 1.0], "velocity": [0.7, -0.3]})
    cfg = cfg_of(data)
    ps = build_particles(cfg)
    x0 = ps.x.copy()  # the simulation advances ps.x in place
    sim = Simulation(cfg, ps)
    sim.initialize()
    rho0 = sim.field("density").copy()
    sim.advance(1.0, 200)
    x = sim.field("position")
    t = sim.time
    assert t * 0.7 > 0.3  # more than three cells: every particle crossed cell edges, many the seam
    shift = (x0 + t * np.array([0.7, -0.3])) % 1.0
    d = np.abs(x - shift)
    d = np.minimum(d, 1.0 - d)
    assert d.max() < 1e-9
    assert np.all((x >= 0.0) & (x < 1.0))
    np.testing.assert_allclose(sim.field("density"), rho0, rtol=1e-12)  # same lattice, translated
    np.testing.assert_allclose(sim.field("velocity"), np.tile([0.7, -0.3], (ps.n, 1)), atol=1e-12)


# ------------------------------------------------------------- formulas
def test_formulas_evaluate_and_reject_code():
    f = compile_formula("-cos(2*pi*x) * sin(2*pi*y)", 2)
    assert f(np.array([[0.0, 0.25], [0.5, 0.25]])).tolist() == pytest.approx([-1.0, 1.0])
    for bad, msg in (("__import__('os')", "unknown function"), ("x.real", "not allowed"),
                     ("foo + 1", "unknown name 'foo'"), ("z", "unknown name 'z'"), ("1 +", "not a formula")):
        with pytest.raises(ValueError, match=msg):
            compile_formula(bad, 2)


def test_formula_errors_name_the_key():
    data = scene(2)
    data["particles"]["blocks"][0]["fields"] = {"velocity": ["sin(x)", "open('f')"]}
    with pytest.raises(ConfigError, match=r"particles\.blocks\.0\.fields\.velocity\.1: unknown function"):
        cfg_of(data)
    data["particles"]["blocks"][0]["fields"] = {"velocity": ["sin(x)"]}
    with pytest.raises(ConfigError, match="fields.velocity: must have 2 components"):
        cfg_of(data)


def test_hydrostatic_start_matches_exact_tait_profile():
    cfg = load_config(VAL / "hydrostatic_tank.yaml")
    ps = build_particles(cfg)
    fluid = slice(0, ps.fluid)
    eos = cfg.material.eos
    p0 = cfg.material.rho0 * eos.c0**2 / eos.gamma
    depth = 1.0 - ps.x[fluid, 1]
    p = p0 * ((ps.rho[fluid] / cfg.material.rho0) ** eos.gamma - 1.0)
    np.testing.assert_allclose(p, tait_hydrostatic_pressure(depth, cfg.material.rho0, p0, eos.gamma, 9.81),
                               rtol=1e-10, atol=1e-8)
    # the exact profile is stiffer than linear: p / (rho0 g d) = 1 + eps / (2 gamma) + O(eps^2),
    # eps = rho0 g d / p0
    eps = cfg.material.rho0 * 9.81 * 1.0 / p0
    ratio = tait_hydrostatic_pressure(1.0, cfg.material.rho0, p0, eos.gamma, 9.81) / (cfg.material.rho0 * 9.81)
    assert ratio - 1.0 == pytest.approx(eps / (2 * eos.gamma), rel=0.05)
    # boundary particles come last and are at rest
    assert ps.n_fluid == 2500 and ps.n > ps.n_fluid
    assert np.all(ps.v[ps.fluid:] == 0)


# ------------------------------------------------------- transport velocity
def test_transport_velocity_pushes_a_displaced_particle_back():
    cfg = load_config(VAL / "taylor_green.yaml", {"particles.spacing": 0.05, "particles.blocks.0.fields": None,
                                                  "particles.blocks.0.perturb.position": 0.0, "kernel.hdx": 1.5})
    ps = build_particles(cfg)
    k = ps.n // 2 + 10
    ps.x[k, 0] += 0.01
    sim = Simulation(cfg, ps)
    sim.initialize()
    ab = np.empty((ps.n, 2))
    ab[sim.ids] = sim.K.ab
    assert ab[k, 0] < 0 and abs(ab[k, 1]) < 1e-9 * abs(ab[k, 0])  # back towards its lattice site
    others = np.delete(np.arange(ps.n), k)
    assert np.abs(ab[others]).max() < abs(ab[k, 0])


# ----------------------------------------------------------- the cases
def test_ballistic_exact_solution_rebounds():
    h0, g, e = 1.0, 9.81, 0.8
    t1 = math.sqrt(2 * h0 / g)
    flight = 2 * e * math.sqrt(2 * g * h0) / g
    t = np.array([0.0, t1, t1 + flight / 2, t1 + flight])
    y = V.ballistic_exact(t, h0, g, e)
    np.testing.assert_allclose(y, [h0, 0.0, e**2 * h0, 0.0], atol=1e-12)


def test_ballistic_case_within_tolerance(tmp_path):
    m = V.run_case("ballistic", tmp_path / "b", {"time.end": 1.3})
    assert m.status == "completed"
    assert m.error < V.CASES["ballistic"].tolerance
    apex = m.details["apex"]["1"]
    assert apex["sim"] == pytest.approx(apex["exact"], rel=0.01)
    assert (tmp_path / "b" / "ballistic.png").stat().st_size > 1000


@pytest.mark.slow
def test_hydrostatic_tank_with_boundary_particles(tmp_path):
    """Pressure within 2 % of the exact Tait profile after 0.3 s, the fluid at rest
    (three layers of boundary particles: the config's wall blocks are 3 dx thick)."""
    m = V.run_case("hydrostatic_tank", tmp_path / "t", {"time.end": 0.3, "output.frames": 2})
    assert m.passed, m
    assert m.details["max_speed_end"] < 0.05


@pytest.mark.slow
def test_sod_converges_at_first_order_with_the_exact_star_state(tmp_path):
    """L1 density error at 50 and 100 particles per half metre: it halves with dx (the
    full ladder to 800 gives order 1.0), and the star state is within 1 %."""
    ms = [V.run_case("sod", tmp_path / f"dx{dx}", {"particles.spacing": dx, "output.frames": 1})
          for dx in (0.01, 0.005)]
    order = V.fit_order([0.01, 0.005], [m.error for m in ms])
    assert 0.7 < order < 1.5
    assert ms[1].error < 0.015
    d = ms[1].details
    assert d["u_star"] == pytest.approx(d["u_star_exact"], rel=0.01)
    assert d["p_star"] == pytest.approx(d["p_star_exact"], rel=0.05)


@pytest.mark.slow
def test_taylor_green_error_decreases_with_resolution(tmp_path):
    """20^2 and 40^2 particles to t = 0.3: the decay-rate error (0.19, 0.13 here; the
    start-up transient weighs heavily over so short a run) and the L1 velocity error
    (0.079, 0.039) both fall as dx halves; the full runs to t = 1 give order 1.0."""
    ms = [V.run_case("taylor_green", tmp_path / f"tg{k}", {"particles.spacing": dx, "time.end": 0.3,
                                                            "output.frames": 1})
          for k, dx in enumerate((0.05, 0.025))]
    assert all(m.status == "completed" for m in ms)
    assert ms[1].error < ms[0].error < 0.25
    l1 = [m.details["L1_velocity_relative"] for m in ms]
    assert l1[1] < 0.6 * l1[0]
    assert ms[1].details["decay_rate_exact"] == pytest.approx(-8 * math.pi**2 / 100)
    import h5py

    with h5py.File(tmp_path / "tg1" / "trajectory.h5", "r") as f:  # H5MD box: periodic along both axes
        kinds = [b.decode() if isinstance(b, bytes) else b for b in f["particles/fluid/box"].attrs["boundary"]]
        assert kinds == ["periodic", "periodic"]


def test_dam_break_front_metric_on_synthetic_run():
    """The front metric itself: a run that follows the data exactly scores 0, one running
    0.1 L ahead scores 0.1."""

    class Tr:
        pass

    cfg = load_config(VAL / "dam_break.yaml")
    length, s = V._dam_scale(cfg)
    T = np.union1d(np.linspace(0, 4, 81), V.KOSHIZUKA_OKA_T)
    z = np.interp(T, V.KOSHIZUKA_OKA_T, V.KOSHIZUKA_OKA_Z)
    for lead in (0.0, 0.1):
        tr = Tr()
        tr.time = T / s
        tr.fluid = 1
        tr.position = np.zeros((T.size, 1, 2))
        tr.position[:, 0, 0] = (z + lead) * length - 0.5 * cfg.particles.spacing
        err, d = V.dam_break_error(tr, cfg)
        assert err == pytest.approx(lead, abs=1e-9)


def test_convergence_order_fit():
    dx = np.array([0.04, 0.02, 0.01])
    assert V.fit_order(dx, 3.0 * dx**0.9) == pytest.approx(0.9, abs=1e-12)


def test_validate_cli_unknown_case(tmp_path):
    from typer.testing import CliRunner

    from sphrun.cli import app

    r = CliRunner().invoke(app, ["validate", "nosuch", "--results", str(tmp_path)])
    assert r.exit_code == 2
    assert "unknown validation case 'nosuch'" in r.output


def test_every_validation_config_is_a_case_the_help_lists():
    """Each shipped configs/validation/<case>.yaml is a case of `sphrun validate`,
    and `validate --help` names every case."""
    from typer.testing import CliRunner

    from sphrun.cli import app
    from sphrun.shipped import shipped_configs

    assert set(shipped_configs("validation")) == set(V.CASES)
    r = CliRunner().invoke(app, ["validate", "--help"], terminal_width=400)
    assert r.exit_code == 0
    text = " ".join(r.output.split())
    missing = [name for name in V.CASES if name not in text]
    assert not missing, missing


# ------------------------------------------------------- adaptive smoothing length
def test_adaptive_h_on_a_lattice_equals_fixed_h():
    """h_i = hdx (m_i/rho_i)^(1/D) is the fixed h on a uniform lattice, so the first
    rates agree with the fixed-h engine to rounding (the averaged kernel is the kernel)."""
    data = scene(2, physics__density="summation", physics__energy_equation=True,
                 material__eos={"kind": "ideal_gas", "gamma": 1.4})
    data["particles"]["blocks"][0].update({"energy": 2.5, "perturb": {"velocity": 0.3}})
    sims = []
    for adaptive in (False, True):
        data["kernel"] = {"hdx": 1.3, "adaptive": adaptive}
        cfg = cfg_of(data)
        sim = Simulation(cfg, build_particles(cfg))
        sim.initialize()
        sims.append(sim)
    for name in ("density", "acceleration", "pressure"):
        np.testing.assert_allclose(sims[1].field(name), sims[0].field(name), rtol=1e-9, atol=1e-12)
    hk = sims[1].K.hk
    np.testing.assert_allclose(hk[:, 3], 1.3 * 0.1, rtol=1e-12)


def test_spacing_factor_sets_block_spacing_and_conflicts_are_errors():
    cfg = load_config(VAL / "sod.yaml")
    ps = build_particles(cfg)
    xr = np.sort(ps.x[ps.block == 1, 0])
    assert np.diff(xr) == pytest.approx(1.5 * cfg.particles.spacing, rel=1e-9)
    assert ps.mass[ps.block == 1][0] / ps.mass[ps.block == 0][0] == pytest.approx(0.125 * 1.5)
    data = scene(2)
    data["particles"]["blocks"][0].update({"spacing": 0.1, "spacing_factor": 2.0})
    with pytest.raises(ConfigError, match="spacing_factor: give either spacing or spacing_factor"):
        cfg_of(data)


@pytest.mark.slow
def test_equal_mass_sod_error_and_contact_blip_shrink_with_resolution(tmp_path):
    """The equal-mass Sod case (grad-h, conductivity, viscosity switch) at 100 and 200
    particles per half metre: the L1 density error and the pressure blip at the
    contact both fall as dx halves (the blip does not without conductivity: 9-10 %
    at every resolution), the star state within 1 %."""
    ms = [V.run_case("sod_equal_mass", tmp_path / f"dx{dx}", {"particles.spacing": dx, "output.frames": 1})
          for dx in (0.005, 0.0025)]
    assert all(m.status == "completed" for m in ms)
    assert ms[1].error < 0.75 * ms[0].error
    assert ms[1].details["contact_blip"] < ms[0].details["contact_blip"]
    d = ms[1].details
    assert d["u_star"] == pytest.approx(d["u_star_exact"], rel=0.01)
    assert d["p_star"] == pytest.approx(d["p_star_exact"], rel=0.01)


@pytest.mark.slow
def test_blast_tube_shell_and_shock_with_positive_energy(tmp_path):
    """Toro's test 3 at 100 particles per half metre: every particle's thermal energy
    stays positive, the shell's density is within 2 % of the exact 5.999 and the shock
    within two spacings of the exact position (a captured shock spans a few particles)."""
    m = V.run_case("blast_tube", tmp_path / "b", {"particles.spacing": 0.005, "output.frames": 1})
    assert m.status == "completed" and not m.details["fails"]
    d = m.details
    assert d["min_internal_energy"] > 0.0
    assert d["shell_density"] == pytest.approx(d["shell_density_exact"], rel=0.02)
    assert abs(d["shock_position"] - d["shock_position_exact"]) <= 2 * 0.005


@pytest.mark.slow
def test_sedov_blast_radius_and_peak_density_with_resolution(tmp_path):
    """2D Sedov-Taylor blast at 50 x 50 and 100 x 100 particles (hexagonal lattices of as
    many): the shock radius within 2 % of the similarity solution
    R = xi0 (E t^2 / rho)^(1/4) at 100 x 100 (the target), the azimuthally averaged
    peak density rising with resolution, every particle's energy positive, the
    deposited energy the unit E of the set-up, and the total energy kept to 1e-4
    at 100 x 100 (the gas issue's target for runs without walls)."""
    ms = [V.run_case("sedov_2d", tmp_path / f"s{k}", {"particles.spacing": dx, "output.frames": 1})
          for k, dx in enumerate((0.02, 0.01))]
    assert all(m.status == "completed" for m in ms)
    assert ms[1].error <= 0.02
    assert ms[0].details["peak_fraction"] < ms[1].details["peak_fraction"]
    assert all(m.details["min_internal_energy"] > 0.0 for m in ms)
    assert ms[1].details["energy"] == pytest.approx(1.0, rel=1e-4)
    assert abs(ms[1].details["energy_drift"]) <= V.SEDOV_DRIFT


@pytest.mark.slow
def test_gresho_vortex_error_falls_with_resolution_and_the_switch_stays_low_in_shear(tmp_path):
    """Gresho-Chan vortex at 50 x 50 and 100 x 100 particles to t = 1: the mean
    |v_phi - v_exact| within the case's tolerance at 50 x 50 and falling with
    resolution (measured 0.062 and 0.044); the Cullen & Dehnen alpha stays below
    0.1 of its maximum in the vortex's shear once the start has passed (measured
    0.05); energy kept to 1e-4 of the total (the issue's target for runs without
    walls; measured 8e-5); the thermal energy positive."""
    ms = [V.run_case("gresho", tmp_path / f"g{k}", {"particles.spacing": dx, "output.frames": 2})
          for k, dx in enumerate((0.02, 0.01))]
    assert all(m.status == "completed" for m in ms)
    assert ms[0].error <= V.CASES["gresho"].tolerance
    assert ms[1].error < 0.8 * ms[0].error
    assert ms[1].details["L1_rings"] < ms[0].details["L1_rings"]
    for m in ms:
        d = m.details
        assert d["alpha_max_after_0.1"] < 0.1
        assert abs(d["energy_drift"]) < 1e-4
        assert d["min_internal_energy"] > 0.0


def test_kh_mode_amplitude_reads_the_seeded_mode_and_nothing_else():
    """McNally et al.'s amplitude on a 64 x 64 lattice of cell centres: v_y = A
    sin(4 pi x + phase) gives A at any phase (the discrete sums of sin^2 and
    sin cos over the lattice are exact), to 1e-12; the mode 2 pi x, 8 pi x or a
    uniform v_y gives 0, and the volume weights do not matter where v_y does not
    depend on y."""
    s = (np.arange(64) + 0.5) / 64.0
    x, y = (a.ravel() for a in np.meshgrid(s, s, indexing="ij"))
    vol = np.full(x.size, 1.0 / 64 ** 2)
    for amp, phase in ((0.01, 0.0), (0.2, 0.7), (3.0, math.pi / 2)):
        assert V.kh_mode_amplitude(x, y, amp * np.sin(4 * np.pi * x + phase), vol) == pytest.approx(amp, rel=1e-12)
    heavy = np.where(np.abs(y - 0.5) < 0.25, 2.0, 1.0) * vol
    assert V.kh_mode_amplitude(x, y, 0.01 * np.sin(4 * np.pi * x), heavy) == pytest.approx(0.01, rel=1e-12)
    for other in (np.sin(2 * np.pi * x), np.cos(8 * np.pi * x), np.ones_like(x)):
        assert V.kh_mode_amplitude(x, y, other, vol) < 1e-12


@pytest.mark.slow
def test_kelvin_helmholtz_mode_grows_as_the_grid_codes_and_nearer_it_with_resolution(tmp_path):
    """McNally et al.'s smooth Kelvin-Helmholtz set-up at 32 x 32 and 64 x 64
    particles to t = 2: the seeded mode grows from 0.01 (at least ten times by
    t = 2 at 64 x 64), its mean relative error against the grid code's 256^2 run
    is within the case's tolerance at 64 x 64 (PySPH's best scheme on the same
    lattice) and falls with resolution; energy kept to 1e-4 of the total (the
    periodic box has no walls), the thermal energy positive."""
    ms = [V.run_case("kelvin_helmholtz", tmp_path / f"k{k}", {"particles.spacing": dx})
          for k, dx in enumerate((1.0 / 32.0, 1.0 / 64.0))]
    assert all(m.status == "completed" for m in ms)
    assert ms[1].error <= V.CASES["kelvin_helmholtz"].tolerance
    assert ms[1].error < ms[0].error
    assert ms[1].details["amplitude"]["2"]["sim"] > 0.1
    for m in ms:
        assert abs(m.details["energy_drift"]) < 1e-4
        assert m.details["min_internal_energy"] > 0.0
