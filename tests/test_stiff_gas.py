"""Stiff-gas terms: density diffusion of kinds antuono and fourtakas, particle
shifting and free-slip walls, each checked for its defining property."""

import math

import numpy as np
import pytest

from sphrun import validation as V
from sphrun.config import load_config
from sphrun.engine import body, pairs
from sphrun.engine.jit import from_python
from sphrun.eos import tait_density
from sphrun.neighbours import brute_force_lists
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation, engine_inputs

from conftest import cfg_of, scene


def _lists(x, radius):
    """The engine's list layout (body.build_list: starts ns[:n], ends ns[n+1:2n+1],
    nb[ns[i]:ns[n+1+i]] and a spare slot each) from the brute-force search."""
    lists = brute_force_lists(x, radius)
    n = len(x)
    ns = np.zeros(2 * n + 2, np.int64)
    for i, nbrs in enumerate(lists):
        ns[i + 1] = ns[i] + len(nbrs) + 1
        ns[n + 1 + i] = ns[i] + len(nbrs)
    ns[2 * n + 1] = 1
    nb = np.zeros(ns[n], np.int32)
    for i, nbrs in enumerate(lists):
        nb[ns[i]:ns[i] + len(nbrs)] = sorted(nbrs)
    return ns, nb


# ------------------------------------------------------------ density diffusion
def test_renormalised_density_gradient_is_exact_for_a_linear_field():
    """Antuono et al.'s <grad rho>_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j is exact
    for a linear field at every particle of a block, its faces and corners included,
    where the plain SPH gradient is off by the missing half of the support."""
    cfg = cfg_of(scene(3, kernel={"kind": "wendland_c2", "hdx": 1.5},
                       physics={"density_diffusion": {"kind": "antuono"}}))
    ps = build_particles(cfg)
    _, prm, _ = engine_inputs(cfg, ps)
    x = ps.x.copy()
    ns, nb = _lists(x, 2.0 * prm.h)
    a = np.array([3.0, -2.0, 5.0])
    rho = 1000.0 + x @ a
    gr = np.zeros_like(x)
    from_python(body._density_gradient)(x, rho, ps.mass.copy(), np.arange(ps.n), ns, nb, gr, prm)  # the general build
    assert np.abs(gr - a).max() < 1e-9 * np.abs(a).max()
    # the same sum without L_i at a corner particle: far from exact
    i = int(np.argmin(x.sum(axis=1)))
    plain = np.zeros(3)
    for j in nb[ns[i]:ns[len(x) + 1 + i]]:
        r_ij = x[i] - x[j]
        r = np.linalg.norm(r_ij)
        q = r / prm.h
        f = prm.gnorm * (-5.0 * q * (1 - q / 2) ** 3) / r  # Wendland C2 (3D): dW/dq = -5 q (1 - q/2)^3
        plain += (rho[j] - rho[i]) * f * r_ij * ps.mass[j] / rho[j]
    assert np.abs(plain - a).max() > 0.3 * np.abs(a).max()


@pytest.mark.parametrize("field", ["linear", "quadratic"])
def test_antuono_correction_removes_every_linear_and_quadratic_difference(field):
    """rho_i - rho_j - (grad rho_i + grad rho_j)/2 . r_ij is zero for a linear or a
    quadratic density (the midpoint rule is exact up to second order), so the
    corrected diffusion acts on the third and higher derivatives only."""
    rng = np.random.default_rng(1)
    A = np.array([[2.0, 0.5], [0.5, -1.0]]) if field == "quadratic" else np.zeros((2, 2))
    b = np.array([3.0, -4.0])
    rho = lambda x: 1000.0 + b @ x + x @ A @ x  # noqa: E731
    grad = lambda x: b + 2.0 * A @ x  # noqa: E731
    for _ in range(20):
        xi, xj = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        r_ij = xi - xj
        left = rho(xi) - rho(xj) - pairs.antuono_correction(grad(xi) @ r_ij, grad(xj) @ r_ij)
        assert abs(left) < 1e-10 * abs(rho(xi) - rho(xj))


def test_fourtakas_hydrostatic_difference_matches_the_exact_tait_column():
    """rho^H_ij = rho0 ((1 + rho0 g . r_ij / p0)^(1/gamma) - 1) is the density difference
    of two particles of a Tait column at rest up to the pressure of the upper one:
    relative error at most (1 - 1/gamma) p_j / p0 (4 % at the floor of a 1 m tank at
    c0 = 40 m/s), against Molteni's uncorrected rho_i - rho_j."""
    rho0, c0, gam, g = 1000.0, 40.0, 7.0, np.array([0.0, -9.81])
    p0 = rho0 * c0**2 / gam
    for depth_j, dy in ((0.0, 0.02), (0.5, 0.05), (0.98, 0.02)):
        p_j = rho0 * 9.81 * depth_j
        p_i = p_j + rho0 * 9.81 * dy  # i lies dy below j
        r_ij = np.array([0.01, -dy])
        exact = tait_density(p_i, rho0, p0, gam) - tait_density(p_j, rho0, p0, gam)
        est = pairs.hydrostatic_difference(rho0, rho0 / p0, g @ r_ij, 1.0 / gam)
        assert abs(est - exact) <= (1 - 1 / gam) * p_j / p0 * abs(exact) + 1e-12 * exact


def test_density_diffusion_keeps_a_tank_at_rest(tmp_path):
    """The hydrostatic tank settles for its 1 s with each corrected kind: the pressure's
    L2 error against the exact Tait profile is no worse than without diffusion (a
    diffusion that ignores the hydrostatic gradient, Molteni's, doubles it by 3 s)."""
    base = V.run_case("hydrostatic_tank", tmp_path / "none", {"output.frames": 2})
    assert base.passed, base
    for kind in ("antuono", "fourtakas"):
        m = V.run_case("hydrostatic_tank", tmp_path / kind,
                       {"output.frames": 2, "physics.density_diffusion": {"kind": kind, "delta": 0.1}})
        assert m.status == "completed"
        assert m.error <= base.error, (kind, m.error, base.error)
        assert m.details["max_speed_end"] < 0.05


# ------------------------------------------------------------------- shifting
def _shift_scene(block_hi=1.0, block_lo=0.0, **shifting):
    """A periodic 2D box (the Taylor-Green case's numerics, with shifting) whose fluid
    moves uniformly at (1, 0.5) m/s: a lattice filling the box, or a slab with two
    free surfaces."""
    return load_config(V.case("taylor_green").config, {
        "particles.spacing": 0.05, "particles.blocks.0.fields": None, "kernel.hdx": 1.5,
        "particles.blocks.0.velocity": [1.0, 0.5], "particles.blocks.0.perturb.position": 0.0,
        "particles.blocks.0.lo": [0.0, block_lo], "particles.blocks.0.hi": [1.0, block_hi],
        "physics.shifting": shifting})


def _shift_of(cfg, move=None):
    ps = build_particles(cfg)
    if move is not None:
        ps.x[move[0]] += move[1]
    sim = Simulation(cfg, ps)
    sim.initialize()
    ds = np.empty((ps.n, 2))
    ds[sim.ids] = sim.K.ds
    return ps, sim, ds


def test_shifting_leaves_a_lattice_alone_and_pushes_a_displaced_particle_back():
    """grad C = 0 on a uniform lattice, so the shift is zero at round-off; a particle
    moved by dx/5 towards a neighbour is shifted back (-A h |u| grad C points away
    from the crowded side), and its neighbours are shifted less than it."""
    cfg = _shift_scene()
    ps, sim, ds = _shift_of(cfg)
    assert sim.spec.shifting
    scale = 2.0 * sim.params.h * math.hypot(1.0, 0.5) / 0.05  # A h |u| / dx: the shift of an O(1) disorder
    assert np.abs(ds).max() < 1e-9 * scale
    k = ps.n // 2 + 10
    ps, sim, ds = _shift_of(cfg, (k, np.array([0.01, 0.0])))
    assert ds[k, 0] < -0.05 * scale and abs(ds[k, 1]) < 1e-9 * abs(ds[k, 0])
    assert np.abs(np.delete(ds, k, axis=0)).max() < abs(ds[k, 0])


def test_shifting_moves_free_surface_particles_only_along_the_surface():
    """A slab with free surfaces at y = 0.3 and 0.7: its outer rows see grad C along
    the normal.  With the free-surface treatment (the divergence of the position
    below 1.5, D = 2 inside) their shift has no normal part and the slab keeps its
    thickness; treating no particle as surface pushes the outer rows outwards."""
    ps, sim, ds = _shift_of(_shift_scene(block_lo=0.3, block_hi=0.7))
    top = ps.x[:, 1] > 0.7 - 0.05
    bottom = ps.x[:, 1] < 0.3 + 0.05
    scale = 2.0 * sim.params.h * math.hypot(1.0, 0.5) / 0.05
    assert np.abs(ds[top | bottom, 1]).max() < 1e-9 * scale
    ps, sim, ds = _shift_of(_shift_scene(block_lo=0.3, block_hi=0.7, surface=1e-6))
    assert ds[top, 1].min() > 0.05 * scale and ds[bottom, 1].max() < -0.05 * scale


# ------------------------------------------------------- dam break, wall pressure
def test_wall_pressure_metric_reproduces_the_published_comparison():
    """On the reference curves themselves the metric gives the figures of the
    reference README (mean absolute error against the experiment over t sqrt(g/H)
    in [2, 6.45]: Marrone et al.'s delta-SPH H/40 0.10, TrixiParticles' WCSPH H/40
    0.19), and finds the experiment's first peak (0.69 at 2.77) and second impact."""
    refs = V.marrone_references()
    mar = V.wall_pressure_metrics(*refs["delta-SPH H/40 (Marrone et al. 2011)"])
    trixi = V.wall_pressure_metrics(*refs["WCSPH H/40 (TrixiParticles)"])
    exp = V.wall_pressure_metrics(*refs["experiment (Buchner 2002)"])
    assert round(mar["mae"], 2) == 0.10 and round(trixi["mae"], 2) == 0.19
    assert exp["mae"] == 0.0
    assert abs(exp["first_peak"] - 0.69) < 0.02 and abs(exp["first_peak_time"] - 2.77) < 0.05
    assert exp["second_rise"] > V.P1_RISE and 5.6 < exp["second_peak_time"] < 6.0
    assert mar["noise"] < 0.05  # a smooth curve: the figure measures noise, not the signal


def test_the_converged_peer_at_the_sensor_height_is_not_the_experiment():
    """De Courcy et al.'s (2024) incompressible delta-SPH at the sensor's height
    (their P4, 0.16 m; 497 points digitised from their figure, averaged in bins of
    0.05): dry until 2.47, 0.15-0.2 at t sqrt(g/H) = 3, 0.45 at 5, the second impact
    above 0.9 near 6.4.  Against it, TrixiParticles' WCSPH H/40 scores 0.042
    (P1_PEER_TOLERANCE), Marrone et al.'s delta-SPH 0.17 and the experiment 0.23:
    the experiment's plateau of 0.55-0.65 from 2.7 on is 0.4 above it at T = 3."""
    refs = V.marrone_references()
    T, P = refs[V.DECOURCY]
    assert np.all(np.diff(T) > 0) and T[0] > 2.46
    at = lambda t: float(np.interp(t, T, P))  # noqa: E731
    assert 0.12 < at(3.0) < 0.2 and 0.42 < at(5.0) < 0.48 and P[(T > 6.3) & (T < 6.5)].max() > 0.9
    scores = {k: V.wall_pressure_metrics(*refs[k])["mae_peer"] for k in refs}
    assert round(scores["WCSPH H/40 (TrixiParticles)"], 3) == V.P1_PEER_TOLERANCE
    assert 0.16 < scores["delta-SPH H/40 (Marrone et al. 2011)"] < 0.18
    assert 0.22 < scores["experiment (Buchner 2002)"] < 0.24
    assert scores[V.DECOURCY] < 0.01  # itself, up to the interpolation between bin means
    eT, eP = refs["experiment (Buchner 2002)"]
    assert float(np.interp(3.0, eT, eP)) - at(3.0) > 0.4


def test_dam_break_pressure_case_reads_the_surge_on_the_wall(tmp_path):
    """The validation case at H/20 up to t sqrt(g/H) = 3.2: the probe P1 is dry until
    the surge arrives, which it does when the experiment's pressure starts rising
    (t sqrt(g/H) = 2.48, Buchner 2002) to within 0.15 (half the spread between the
    experiment, 2.48, and the peers: Marrone 2.58, TrixiParticles 2.73); the density
    stays within 3 % of rho0 until then.  Free-slip walls and Antuono's diffusion are
    on (the config).  The arrival is the first fluid within the sensor's support
    (wet: 0); the shipped threshold (0.25) waits for fluid over the sensor, at this
    coarse spacing 0.1-0.2 later."""
    T_end = 3.2
    m = V.run_case("dam_break_pressure", tmp_path / "dbp", {
        "particles.spacing": 0.03, "time.end": T_end * math.sqrt(0.6 / 9.81), "output.frames": 8,
        "probes.0.every": 0.002, "probes.0.wet": 0.0,
        # walls 0.12 m thick, as in the sweep: four layers hold the support 2h = 4 dx at this spacing
        "particles.blocks.1.lo": [-0.12, -0.12], "particles.blocks.1.hi": [3.3396, 0.0],
        "particles.blocks.2.lo": [-0.12, 0.0], "particles.blocks.3.hi": [3.3396, 4.0],
        "domain.lo": [-0.16, -0.16], "domain.hi": [3.38, 4.2]})
    assert m.status == "completed"
    tr = V.load(tmp_path / "dbp")
    t, p = tr.probes["P1"]
    T = t * math.sqrt(9.81 / 0.6)
    assert np.all(np.isnan(p[T < 2.2]))  # no water at the wall yet
    assert abs(m.details["arrival_time"] - 2.48) < 0.15, m.details
    assert (tmp_path / "dbp" / "dam_break_pressure.png").exists()
    spec = V.load(tmp_path / "dbp").terms
    assert any("Antuono" in s for s in spec) and any("free slip" in s for s in spec)
    assert not any("inside a wall" in f for f in m.details["fails"])
    assert V.dam_pressure_peer(tmp_path / "dbp") == m.details["mae_peer"]  # the sweep's metric is the case's


# ----------------------------------------------------------------------- walls
def _tank_with_intruder(tmp_path, **over):
    """The hydrostatic tank with one more fluid particle, 3 mm below the centres of the
    floor's top layer of boundary particles: inside the wall."""
    cfg = load_config(V.case("hydrostatic_tank").config, {
        "time.end": 0.002, "output.frames": 1,
        "particles.blocks": load_config(V.case("hydrostatic_tank").config).model_dump()["particles"]["blocks"]
        + [{"kind": "points", "positions": [[0.51, -0.013]]}], **over})
    ps = build_particles(cfg)
    intruder = int(np.nonzero(np.all(np.isclose(ps.x, [0.51, -0.013]), axis=1))[0][0])
    return cfg, ps, intruder


def test_boundary_normals_point_into_the_fluid_and_a_fluid_particle_inside_a_wall_stops_the_run(tmp_path):
    """The floor's top layer has the normal (0, 1), the left wall's inner layer (1, 0),
    the middle of the three layers none; the intruder is flagged at t = 0 (by the one
    boundary particle within dx of it) and the run stops naming it, or with
    checks.warn: [wall] goes on and the summary names it; the tank alone flags nothing."""
    import sphrun

    cfg, ps, intruder = _tank_with_intruder(tmp_path)
    assert intruder < ps.fluid  # a fluid particle
    sim = Simulation(cfg, ps)
    sim.initialize()
    x = np.empty_like(sim.S.x)
    x[sim.ids] = sim.S.x
    bn = np.empty_like(x)
    bn[sim.ids] = sim.K.bn
    top = np.isclose(x[:, 1], -0.01) & (x[:, 0] > 0.1) & (x[:, 0] < 0.9)
    middle = np.isclose(x[:, 1], -0.03) & (x[:, 0] > 0.1) & (x[:, 0] < 0.9)
    inner = np.isclose(x[:, 0], -0.01) & (x[:, 1] > 0.1) & (x[:, 1] < 0.9)
    assert np.allclose(bn[top], [0.0, 1.0]) and np.allclose(bn[inner], [1.0, 0.0])
    assert np.all(bn[middle] == 0.0)
    flagged = sim.K.inwall[sim.K.inwall > 0]  # per boundary particle: 1 + the fluid particle behind it
    assert flagged.size == 1 and sim.ids[flagged[0] - 1] == intruder
    res = sphrun.run(cfg, tmp_path / "stop")
    assert res.status == "unstable" and "inside a wall" in res.reason and res.failed_particles == [intruder]
    cfg, _, _ = _tank_with_intruder(tmp_path, **{"checks.warn": ["wall"]})
    res = sphrun.run(cfg, tmp_path / "warn")
    assert res.status == "completed"
    assert any("inside a wall" in w and f"first particle {intruder} " in w for w in res.warnings)
    m = V.run_case("hydrostatic_tank", tmp_path / "tank", {"time.end": 0.05, "output.frames": 1})
    assert m.status == "completed"


# ------------------------------------------------------------------ free slip
def _film(slip: str, velocity=(0.0, 0.0)):
    """A film one particle thick on a floor of three layers of boundary particles,
    in a periodic strip, no gravity, its density 1 % below rho0 (p < 0, as a film's
    half-empty kernel gives it), moving at ``velocity``; the accelerations and
    pressures after one evaluation, fluid particles only."""
    d = {"name": "film", "dimension": 2,
         "domain": {"lo": [0.0, -0.1], "hi": [1.0, 0.5], "periodic": [True, False]},
         "particles": {"spacing": 0.02, "blocks": [
             {"kind": "lattice", "lo": [0.0, 0.0], "hi": [1.0, 0.02], "density": 990.0, "velocity": list(velocity)},
             {"kind": "lattice", "lo": [0.0, -0.06], "hi": [1.0, 0.0], "boundary": True}]},
         "kernel": {"kind": "wendland_c2", "hdx": 1.75},
         "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 20.0, "gamma": 7.0}},
         "physics": {"artificial_viscosity": {"alpha": 0.1, "beta": 0.0}, "wall_slip": slip},
         "time": {"end": 0.01}, "output": {"frames": 1}}
    cfg = cfg_of(d)
    ps = build_particles(cfg)
    sim = Simulation(cfg, ps)
    sim.initialize()
    a = np.empty((ps.n, 2))
    a[sim.ids] = sim.S.a
    p = np.empty(ps.n)
    p[sim.ids] = sim.K.p
    return a[:ps.fluid], p[:ps.fluid]


def test_a_free_slip_wall_does_not_drag_a_film_along_it():
    """A film sliding at 1 m/s along a free-slip wall feels no drag (a_x = 0 to
    round-off: no physical viscosity with the wall, and the artificial viscosity
    sees the approach along the wall's normal only); along a no-slip wall every
    particle of the same film is slowed."""
    a0_move, p = _film("no_slip", (1.0, 0.0))
    assert np.all(p < 0.0)
    drag = -a0_move[:, 0].max()
    assert drag > 0.0
    a_move, _ = _film("free_slip", (1.0, 0.0))
    assert np.abs(a_move[:, 0]).max() < 1e-9 * drag
