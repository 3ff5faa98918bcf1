"""Gas-dynamics terms: artificial conductivity, the viscosity switch, the energy
equation's asymmetric form and the positivity check, each checked for its
defining property on a small 1D tube."""

import h5py
import numpy as np
import pytest

import sphrun
from sphrun.config import parse_config
from sphrun.errors import ConfigError
from sphrun.engine import pairs
from sphrun.riemann import State, shock_speed, star_state
from sphrun.scenes import build_particles

from conftest import cfg_of

GAMMA = 1.4
SOD_LEFT, SOD_RIGHT = State(1.0, 0.0, 1.0), State(0.125, 0.0, 0.1)   # Sod's states (rho, u, p)


def tube(left, right, dx=0.005, end=0.1, factor=1.0, periodic=False, physics=None, checks=None, kernel=None):
    """A 1D ideal-gas tube with the jump at x = 0: walls at +-1 (or a periodic [-0.5, 0.5));
    summation density, adaptive h, Monaghan viscosity (alpha 1, beta 2), as the Sod case."""
    lo = -0.5 if periodic else -1.0
    d = {"name": "tube", "dimension": 1, "seed": 0,
         "domain": {"lo": [-0.5], "hi": [0.5], "periodic": [True]} if periodic else {"lo": [-1.1], "hi": [1.1]},
         "particles": {"spacing": dx, "blocks": [
             {"kind": "lattice", "lo": [lo], "hi": [0.0], **left},
             {"kind": "lattice", "lo": [0.0], "hi": [-lo], "spacing_factor": factor, **right}]},
         "kernel": {"kind": "cubic_spline", "hdx": 2.0, "adaptive": True, **(kernel or {})},
         "material": {"rho0": 1.0, "eos": {"kind": "ideal_gas", "gamma": GAMMA}},
         "physics": {"density": "summation", "energy_equation": True,
                     "artificial_viscosity": {"alpha": 1.0, "beta": 2.0}, **(physics or {})},
         "time": {"end": end, "cfl": 0.25}, "output": {"frames": 4}, "checks": checks or {}}
    if not periodic:
        d["boundaries"] = [{"kind": "plane", "point": [-1.0], "normal": [1.0], "response": {"restitution": 1.0}},
                           {"kind": "plane", "point": [1.0], "normal": [-1.0], "response": {"restitution": 1.0}}]
    return cfg_of(d)


def _frames(run_dir, name):
    with h5py.File(run_dir / "trajectory.h5", "r") as f:
        return f[f"particles/fluid/{name}/value"][...]


# ------------------------------------------------------------------ conductivity
def test_conduction_pair_is_antisymmetric_and_runs_from_hot_to_cold():
    """Price 2008's pair term m_j alpha_u v_sig (E_i - E_j)/rhobar r^.grad W: with equal
    masses the two particles' rates cancel (energy kept), the hotter particle cools,
    and there is no flux between equal energies or (pressure signal) equal pressures."""
    f, r = -3.0, 0.01  # grad_i W_ij = f r_ij, f < 0 for a decreasing kernel
    args = dict(mj=0.5, alpha_u=1.0, rhoi=1.0, rhoj=0.25, pi=1.0, pj=0.4, r=r, f=f)
    for signal, udotr in ((1, 0.0), (2, -0.02), (3, 0.0)):
        hot = pairs.conduction(Ei=2.5, Ej=1.0, udotr=udotr, signal=signal, cbar=0.7, **args)
        back = pairs.conduction(Ei=1.0, Ej=2.5, udotr=udotr, signal=signal, cbar=0.7,
                                **{**args, "rhoi": 0.25, "rhoj": 1.0, "pi": 0.4, "pj": 1.0})
        assert hot < 0.0 and hot == pytest.approx(-back, rel=1e-14)
        assert pairs.conduction(Ei=1.0, Ej=1.0, udotr=udotr, signal=signal, cbar=0.7, **args) == 0.0
    assert pairs.conduction(Ei=2.0, Ej=1.0, udotr=0.0, signal=1, cbar=0.7, **{**args, "pj": 1.0}) == 0.0
    # v_sig = sqrt(|p_i - p_j| / rhobar): 0.6 / 0.625
    expected = 0.5 * 1.0 * np.sqrt(0.6 / 0.625) * 1.5 / 0.625 * f * r
    assert pairs.conduction(Ei=2.5, Ej=1.0, udotr=0.0, signal=1, cbar=0.7, **args) == pytest.approx(expected)
    # the sound signal v_sig = cbar conducts between equal pressures too (a wall-heated gas at rest)
    even = pairs.conduction(Ei=2.0, Ej=1.0, udotr=0.0, signal=3, cbar=0.7, **{**args, "pj": 1.0})
    assert even == pytest.approx(0.5 * 0.7 * 1.0 / 0.625 * f * r)


def test_conductivity_keeps_a_contact_in_pressure_equilibrium(tmp_path):
    """A contact at rest with equal pressures on both sides (density 1 | 0.25, equal
    masses, periodic): summation smooths the density across it while the energy
    stays a step, so the pressure jumps there (40 % at t = 0) and rings for ever
    without conductivity.  Price 2008's term smooths the energy until p is uniform
    again: over the later frames the largest |p - p0| is at most half of what it is
    without it, and the total energy is kept (pairwise exchange; no walls)."""
    def blip(physics):
        cfg = tube({"density": 1.0, "pressure": 1.0}, {"density": 0.25, "pressure": 1.0}, dx=0.0025, factor=4.0,
                   end=0.2, periodic=True, physics=physics)
        res = sphrun.run(cfg, tmp_path / str(bool(physics)))
        assert res.status == "completed"
        obs = sphrun.load(res.outdir).observables
        total = obs["kinetic_energy"] + obs["thermal_energy"]
        assert abs(total[-1] - total[0]) <= 1e-5 * total[0]
        return np.abs(_frames(res.outdir, "pressure")[1:] - 1.0).max(axis=1).mean()

    without = blip({})
    with_ac = blip({"artificial_conductivity": {"alpha_u": 1.0}})
    assert without > 0.3  # the blip the term is for
    assert with_ac <= 0.5 * without


# -------------------------------------------------------------- viscosity switch
def test_viscosity_switch_decays_in_smooth_flow_and_rises_in_the_shock(tmp_path):
    """Morris & Monaghan 1997: in gas at rest alpha decays from its maximum to the
    floor as alpha_min + (alpha - alpha_min) exp(-t C c / h) (forward Euler's error
    on the decayed part is about n (dt/tau)^2 / 2, 7 % for the ~170 steps of
    dt/tau ~ 0.03 here: 10 % allowed); ahead of the Sod shock it has decayed too, and at the shock the
    source max(-div u, 0) holds it well above the floor."""
    sw = {"alpha_min": 0.1, "decay": 0.2}
    cfg = tube({"density": 1.0, "pressure": 1.0}, {"density": 0.125, "pressure": 0.1}, end=0.2,
               physics={"artificial_viscosity": {"alpha": 1.0, "beta": 2.0, "switch": sw}})
    res = sphrun.run(cfg, tmp_path / "sod")
    assert res.status == "completed"
    tr = sphrun.load(res.outdir)
    x, t = tr.position[-1][:, 0], float(tr.time[-1])
    alpha = _frames(res.outdir, "viscosity_alpha")
    assert np.all(alpha[0] == 1.0) and np.all((alpha >= 0.1) & (alpha <= 1.0))
    # the left state, untouched between the fan's head (x = -c t = -0.24) and what the wall
    # at -1 sends in (its cut kernel: a sound wave that reaches -0.76)
    rest = (x > -0.7) & (x < -0.3)
    h = 2.0 * 0.005  # h = hdx m / rho with the left state's spacing
    tau = h / (sw["decay"] * np.sqrt(GAMMA * 1.0 / 1.0))
    expected = 0.9 * np.exp(-t / tau)
    assert np.allclose(alpha[-1][rest] - 0.1, expected, rtol=0.1)
    star = star_state(SOD_LEFT, SOD_RIGHT, GAMMA)
    shock = t * shock_speed(SOD_RIGHT, star.p, GAMMA, +1.0)
    assert alpha[-1][np.abs(x - shock) < 0.03].max() > 0.35
    assert alpha[-1][(x > shock + 0.05) & (x < 0.9)].max() < 0.15


def test_cullen_dehnen_switch_sources_only_where_the_flow_starts_to_converge(tmp_path):
    """Cullen & Dehnen 2010: alpha starts at its floor and has no source in gas at
    rest or in the rarefaction (div u >= 0, not starting to converge), so it stays
    there exactly; the Sod shock raises it within a step (the shock region here:
    0.40), and behind the shock it decays towards alpha_loc = 0 with tau = h/(C c)
    (measured 0.14 between the contact and 0.08 behind the shock)."""
    sw = {"kind": "cullen_dehnen", "alpha_min": 0.05, "decay": 0.2}
    cfg = tube({"density": 1.0, "pressure": 1.0}, {"density": 0.125, "pressure": 0.1}, end=0.2,
               physics={"artificial_viscosity": {"alpha": 1.0, "beta": 2.0, "switch": sw}})
    res = sphrun.run(cfg, tmp_path / "sod")
    assert res.status == "completed"
    tr = sphrun.load(res.outdir)
    x, t = tr.position[-1][:, 0], float(tr.time[-1])
    alpha = _frames(res.outdir, "viscosity_alpha")
    assert np.all(alpha[0] == 0.05) and np.all((alpha >= 0.05) & (alpha <= 1.0))
    star = star_state(SOD_LEFT, SOD_RIGHT, GAMMA)
    shock = t * shock_speed(SOD_RIGHT, star.p, GAMMA, +1.0)
    contact = star.u * t
    rest = ((x > -0.7) & (x < -0.3)) | ((x > shock + 0.05) & (x < 0.9))
    fan = (x > -0.25) & (x < -0.05)
    assert np.all(alpha[-1][rest] == 0.05)
    assert np.all(alpha[-1][fan] == 0.05)
    assert alpha[-1][np.abs(x - shock) < 0.03].max() > 0.35
    assert alpha[-1][(x > contact + 0.02) & (x < shock - 0.08)].max() < 0.2


def test_cullen_dehnen_run_stopped_and_resumed_is_bit_for_bit(tmp_path):
    """The switch keeps alpha and the last div u in the state: a run stopped
    mid-way (at a checkpoint) and resumed writes the frames of one that never
    stopped, bit for bit."""
    from sphrun.runner import resume

    sw = {"kind": "cullen_dehnen", "alpha_min": 0.05, "decay": 0.2}
    cfg = tube({"density": 1.0, "pressure": 1.0}, {"density": 0.125, "pressure": 0.1}, end=0.1,
               physics={"artificial_viscosity": {"alpha": 1.0, "beta": 2.0, "switch": sw}})
    full = sphrun.run(cfg, tmp_path / "full")
    part = sphrun.run(cfg, tmp_path / "part", max_steps=full.steps // 2)
    assert full.status == "completed" and part.steps == full.steps // 2
    assert resume(part.outdir).status == "completed"
    for name in ("position", "velocity", "density", "internal_energy", "viscosity_alpha"):
        assert np.array_equal(_frames(full.outdir, name), _frames(part.outdir, name)), name


def test_cullen_dehnen_alpha_rises_at_once_and_decays_at_its_rate():
    """The update rule itself (pairs.cullen_dehnen_alpha): a compression that starts
    raises alpha to alpha_loc in one step; with no source alpha decays as
    exp(-dt C c / h) towards 0, held at alpha_min; pure rotation (curl >> div)
    gives no source; a cold particle at rest (c = 0, div = curl = 0) stays put."""
    h, c, C, dt = 0.01, 1.0, 0.1, 1e-3
    # div u going from 0 to -10 in dt: A = xi 1e4, xi ~ 1 (no curl)
    a = pairs.cullen_dehnen_alpha(0.0, 0.0, 1.0, -10.0, 0.0, 0.0, h, c, C, dt)
    d2 = 100.0
    xi = d2 / (d2 + 1e-4 * c * c / (h * h))
    hA = h * h * xi * 1e4
    assert a == pytest.approx(hA / (hA + c * c), rel=1e-12)
    a = pairs.cullen_dehnen_alpha(0.5, 0.0, 1.0, -1.0, -1.0, 0.0, h, c, C, dt)   # steady compression
    assert a == pytest.approx(0.5 * np.exp(-dt * C * c / h), rel=1e-12)
    assert pairs.cullen_dehnen_alpha(0.5, 0.45, 1.0, 0.0, 0.0, 0.0, h, c, C, 0.5) == 0.45  # 0.5 e^-5 < 0.45
    a_rot = pairs.cullen_dehnen_alpha(0.0, 0.0, 1.0, -1e-3, 0.0, 50.0, h, c, C, dt)
    assert a_rot < 1e-8
    assert pairs.cullen_dehnen_alpha(0.3, 0.0, 1.0, 0.0, 0.0, 0.0, h, 0.0, C, dt) == 0.3


# ---------------------------------------------------------------- positivity
def _blast(tmp_path, name, **physics):
    """Toro's test 3 (p 1000 | 0.01, density 1 | 1) at 100 particles per metre, to t = 0.012."""
    cfg = tube({"density": 1.0, "pressure": 1000.0}, {"density": 1.0, "pressure": 0.01}, dx=0.01, end=0.012,
               physics=physics, checks={"warn": ["positivity"]} if name == "warn" else None)
    return sphrun.run(cfg, tmp_path / name)


def test_positivity_check_stops_a_blast_with_negative_energy_and_the_asymmetric_form_keeps_it_positive(tmp_path):
    """Eq. 16's symmetric energy equation drives the first particle right of a
    strong contact to E < 0 (it takes half its neighbour's p/rho^2): the check
    stops the run there by default and names the particle, and set to warn it
    lets the run complete with the count in the summary.  The asymmetric form
    dE_i = p_i/rho_i^2 drho_i cannot cross zero that way: every frame positive."""
    res = _blast(tmp_path, "stop")
    assert res.status == "unstable" and "non-positive thermal energy" in res.reason
    assert res.failed_particles and 100 <= res.failed_particles[0] <= 105  # just right of the contact
    res = _blast(tmp_path, "warn")
    assert res.status == "completed"
    assert any(w.startswith("non-positive thermal energy") for w in res.warnings)
    res = _blast(tmp_path, "asymmetric", energy_form="asymmetric")
    assert res.status == "completed" and not any("thermal energy" in w for w in res.warnings)
    assert _frames(res.outdir, "internal_energy").min() > 0.0


# ------------------------------------------------------------ config and fields
def test_energy_and_temperature_formulas_set_the_initial_state():
    """fields.energy sets a point blast's energy directly (E per particle from the
    formula); fields.temperature sets E = cv T where the energy equation runs."""
    cfg = tube({"density": 1.0, "fields": {"energy": "1 + 100 * exp(-(x / 0.05)**2)"}},
               {"density": 1.0, "fields": {"temperature": "300 + 0 * x"}})
    ps = build_particles(cfg)
    x = ps.x[:, 0]
    left = x < 0
    assert np.allclose(ps.energy[left], 1 + 100 * np.exp(-(x[left] / 0.05) ** 2))
    assert np.allclose(ps.energy[~left], cfg.material.cv * 300.0)


@pytest.mark.parametrize("change, key", [
    ({"physics": {"density": "summation", "energy_equation": False, "artificial_conductivity": {}}},
     "physics.artificial_conductivity"),
    ({"physics": {"energy_form": "asymmetric"}}, "physics.energy_form"),
    ({"physics": {"formulation": "pressure_energy"}}, "physics.formulation"),
    ({"material": {"rho0": 1.0, "eos": {"kind": "ideal_gas"}},
      "physics": {"energy_equation": True, "formulation": "pressure_energy"}}, "physics.formulation"),
    ({"physics": {"artificial_viscosity": {"alpha": 0.5, "switch": {"alpha_min": 0.8}}}},
     "physics.artificial_viscosity.switch.alpha_min"),
    ({"particles": {"spacing": 0.1, "blocks": [{"kind": "lattice", "lo": [0.0], "hi": [1.0], "pressure": 1.0,
                                                "fields": {"energy": "1 + x"}}]}},
     "particles.blocks.0.fields.energy"),
])
def test_gas_options_refuse_what_does_not_combine(change, key):
    d = {"name": "t", "dimension": 1, "domain": {"lo": [-1.0], "hi": [2.0]},
         "particles": {"spacing": 0.1, "blocks": [{"kind": "lattice", "lo": [0.0], "hi": [1.0]}]},
         "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 10.0}}, "time": {"end": 0.1}}
    d.update(change)
    with pytest.raises(ConfigError) as e:
        parse_config(d, "<test>")
    assert e.value.path == key


# ------------------------------------------------------------------------ grad-h
def _wavy(positions, velocities, grad_h, hdx=1.2):
    """200 equal-mass particles in a periodic unit line, spacing varying by a factor 4
    (so h does), pressure 1, no viscosity, the asymmetric energy equation."""
    n = len(positions)
    return cfg_of({
        "name": "wavy", "dimension": 1, "domain": {"lo": [0.0], "hi": [1.0], "periodic": [True]},
        "particles": {"spacing": 1.0 / n, "blocks": [
            {"kind": "points", "positions": [[float(p)] for p in positions],
             "velocities": [[float(v)] for v in velocities], "mass": 1.0 / n, "density": 1.0, "pressure": 1.0}]},
        "kernel": {"kind": "cubic_spline", "hdx": hdx, "adaptive": True, "grad_h": grad_h, "h_max": 0.1},
        "material": {"rho0": 1.0, "eos": {"kind": "ideal_gas", "gamma": GAMMA}},
        "physics": {"density": "summation", "energy_equation": True, "energy_form": "asymmetric",
                    "artificial_viscosity": None},
        "time": {"end": 0.01}})


def test_grad_h_density_rate_is_the_time_derivative_of_the_solved_density():
    """With h solved together with rho (rho_i = m_i (hdx/h_i)^D) the density is a
    function of the positions alone, and the grad-h energy equation's rate
    dE_i/dt = p_i/(Omega_i rho_i^2) sum_j m_j u_ij . grad W_ij(h_i) is p_i/rho_i^2 times
    its exact time derivative (Springel & Hernquist 2002).  Checked against
    a centred finite difference of the solved density along the velocity field
    (relative error of the FD O(eps^2) ~ 1e-7; the Newton tolerance 1e-6 on h gives
    1e-6 in rho): within 1e-4 of the largest rate; the same sum without 1/Omega, off by
    the grad-h term, misses it by more than 1 %."""
    from sphrun.simulation import Simulation

    n = 200
    s = (np.arange(n) + 0.5) / n
    x = s + 0.12 * np.sin(2 * np.pi * s)  # dx/ds from 0.25 to 1.75: spacing (and h) varies 7-fold
    v = 0.3 * np.sin(2 * np.pi * x + 1.0)
    sim = Simulation(_wavy(x, v, True), build_particles(_wavy(x, v, True)))
    sim.initialize()
    rho, p = sim.field("density"), sim.field("pressure")
    de = np.empty(n)
    de[sim.ids] = sim.S.dE
    om = np.empty(n)
    om[sim.ids] = sim.K.om
    rate = de * rho**2 / p  # (1/Omega_i) sum_j m_j u_ij . grad W(h_i)
    eps = 1e-5

    def solved(dt):
        c = _wavy((x + dt * v) % 1.0, v, True)
        other = Simulation(c, build_particles(c))
        other.initialize()
        return other.field("density")

    fd = (solved(eps) - solved(-eps)) / (2 * eps)
    scale = np.abs(fd).max()
    assert np.abs(om - 1).max() > 0.01  # the grad-h term matters
    assert np.abs(rate - fd).max() <= 1e-4 * scale
    assert np.abs(rate * om - fd).max() > 1e-2 * scale
    assert np.allclose(sim.K.hk[:, 3], 1.2 * sim.S.m / sim.S.rho, rtol=1e-5)  # h = hdx m / rho, solved


# ------------------------------------------------------------- pressure-energy
@pytest.mark.parametrize("grad_h", [True, False])
def test_pressure_energy_is_the_density_formulation_where_the_energy_is_even(grad_h):
    """Where every particle has the same E, the pressure-energy terms reduce to the
    density formulation's: y_i = E rho_i, so (gamma-1)^2 E^2 / P_i = p_i / rho_i^2,
    and with the grad-h terms (Hopkins 2013) dy/dh = E drho/dh, so
    (gamma-1)^2 E^2 f_ij / P_i = p_i / (Omega_i rho_i^2).  On the wavy line (h
    varying 7-fold, Omega up to 1.1 away from 1) the two give the same pressure,
    accelerations and energy rates to rounding (1e-12 of the largest)."""
    from sphrun.simulation import Simulation

    n = 200
    s = (np.arange(n) + 0.5) / n
    x = s + 0.12 * np.sin(2 * np.pi * s)
    v = 0.3 * np.sin(2 * np.pi * x + 1.0)
    out = []
    for formulation in ("density_energy", "pressure_energy"):
        cfg = _wavy(x, v, grad_h)
        cfg = cfg.model_copy(update={"physics": cfg.physics.model_copy(update={"formulation": formulation})})
        sim = Simulation(cfg, build_particles(cfg))
        sim.initialize()
        assert sim.spec.pressure_energy == (formulation == "pressure_energy")
        out.append({k: sim.field(k).copy() for k in ("pressure", "acceleration", "density")}
                   | {"dE": sim.S.dE[np.argsort(sim.ids)].copy(), "om": sim.K.om.copy()})
    a, b = out
    if grad_h:
        assert np.abs(a["om"] - 1).max() > 0.01  # the grad-h terms matter here
    for k in ("pressure", "acceleration", "dE", "density"):
        assert np.abs(a[k] - b[k]).max() <= 1e-12 * np.abs(a[k]).max(), k


@pytest.mark.parametrize("grad_h", [True, False])
def test_pressure_energy_keeps_a_contact_in_pressure_equilibrium_without_conductivity(tmp_path, grad_h):
    """The contact of test_conductivity_keeps_a_contact_in_pressure_equilibrium
    (density 1 | 0.25, equal pressures, equal masses, periodic, hdx 2), h lagged
    or solved with the density.  The density formulation's pressure jumps there
    (the summed density is smooth, the energy a step): by 41-72 % in every frame.
    The pressure-energy formulation sums the energy density (gamma - 1) sum_j m_j
    E_j W_ij, even across the contact (Saitoh & Makino 2013, sec. 4.1), so without
    any conductivity what is left is the sum's sampling error where a particle's
    kernel reaches few of the sparse side's particles (measured 8-10 %; 25 % with h
    solved at hdx 1.2, 5 % there for a contact of 2): after the first step (where a
    lagged h still has the initial density's) at most a quarter of the density
    formulation's smallest, and the total energy is kept."""
    def blip(formulation):
        cfg = tube({"density": 1.0, "pressure": 1.0}, {"density": 0.25, "pressure": 1.0}, dx=0.0025, factor=4.0,
                   end=0.2, periodic=True, physics={"formulation": formulation}, kernel={"grad_h": grad_h})
        res = sphrun.run(cfg, tmp_path / formulation)
        assert res.status == "completed"
        obs = sphrun.load(res.outdir).observables
        total = obs["kinetic_energy"] + obs["thermal_energy"]
        assert abs(total[-1] - total[0]) <= 1e-5 * total[0]
        return np.abs(_frames(res.outdir, "pressure") - 1.0).max(axis=1)[1:]

    dens, pe = blip("density_energy"), blip("pressure_energy")
    assert dens.min() > 0.4
    assert pe.max() <= 0.25 * dens.min()
