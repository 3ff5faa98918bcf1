"""The engine's physics: conservation, exact solutions and boundaries, with stated tolerances."""

import numba
import numpy as np
import pytest

from sphrun import layout as L
from sphrun.simulation import Simulation
from sphrun.scenes import build_particles

from conftest import cfg_of, scene


def simulate(data, t_stop=None, max_steps=10**6):
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    rep0 = sim.initialize()
    assert rep0.status == L.S_OK
    rows = [rep0.obs]
    t_stop = cfg.time.end if t_stop is None else t_stop
    while sim.time < t_stop * (1 - 1e-12) and sim.step < max_steps:
        rep = sim.advance(t_stop, max_steps - sim.step)
        rows.append(rep.obs)
        assert rep.status == L.S_OK, L.STATUS_NAMES[rep.status]
    return sim, np.concatenate(rows)


def total_energy(obs):
    return obs[:, L.O_EKIN] + obs[:, L.O_ETHERM] + obs[:, L.O_EPOT]


# ---------------------------------------------------------------- conservation
@pytest.mark.parametrize("dim", [2, 3])
def test_pair_forces_conserve_linear_momentum(dim):
    """No boundaries or body forces: sum m_i a_i = 0 pair by pair, so P stays at its
    initial value to round-off (relative 1e-12 of sum m|v|), with AV, viscosity and
    the energy equation all on."""
    data = scene(dim, particles__blocks__0__perturb={"velocity": 0.5, "position": 0.2, "pressure": 0.02},
                 physics={"artificial_viscosity": {"alpha": 1.0, "beta": 2.0}, "viscosity": {"nu": 1e-3},
                          "energy_equation": True},
                 particles__spacing=0.125 if dim == 3 else 0.1, time__end=0.1)
    sim, obs = simulate(data)
    p = obs[:, L.O_MOM:L.O_MOM + dim]
    scale = np.sum(sim.field("mass")[:, None] * np.abs(sim.field("velocity")))
    assert sim.step > 20
    assert np.abs(p - p[0]).max() <= 1e-12 * scale


def _energy_error(dt):
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.05}, physics={"artificial_viscosity": None},
                 time={"end": 0.1, "dt": dt})
    sim, obs = simulate(data)
    e = total_energy(obs)
    return np.abs(e - e[0]).max() / obs[:, L.O_EKIN].max()


def test_inviscid_energy_is_conserved_to_second_order_in_dt():
    """Tait fluid, continuity density, no AV: kinetic + elastic energy is conserved
    up to the leap-frog error, which falls ~4x when dt halves (observed order > 1.7)."""
    errs = [_energy_error(dt) for dt in (1e-3, 5e-4, 2.5e-4)]
    assert errs[0] < 0.05
    order = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert min(order) > 1.7, (errs, order)


def test_viscous_dissipation_heats_the_fluid():
    """Morris viscosity with the energy equation: kinetic energy goes into thermal
    energy, total energy kept to 1 % of the kinetic energy lost.  AV at alpha = beta = 0
    adds nothing (bit for bit, tests/test_specialisation.py) and shares the momentum
    test's engine variant."""
    data = scene(2, particles__blocks__0__perturb={"velocity": 0.3},
                 physics={"artificial_viscosity": {"alpha": 0.0, "beta": 0.0}, "viscosity": {"nu": 0.05},
                          "energy_equation": True},
                 time={"end": 0.05, "dt": 2.5e-4}, material__energy=0.0)
    sim, obs = simulate(data)
    ek, et = obs[:, L.O_EKIN], obs[:, L.O_ETHERM]
    lost = ek[0] - ek[-1]
    assert lost > 0.3 * ek[0]
    assert et[-1] - et[0] > 0
    e = total_energy(obs)
    assert abs(e[-1] - e[0]) < 0.01 * lost


# ---------------------------------------------------------------- exact solutions
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_free_fall_is_exact(dim):
    """One particle, no neighbours, gravity: leap-frog is exact for constant
    acceleration, z(t) = z0 - g t^2 / 2 to round-off."""
    g = [0.0] * dim
    g[-1] = -9.81
    z0 = 1.5
    data = scene(dim, particles__blocks=[{"kind": "points", "positions": [[0.5] * (dim - 1) + [z0]]}],
                 physics={"gravity": g}, domain={"lo": [-1.0] * dim, "hi": [2.0] * dim}, time__end=0.5)
    sim, obs = simulate(data)
    t = sim.time
    assert t == pytest.approx(0.5, abs=1e-15)
    z = sim.field("position")[0, -1]
    assert z == pytest.approx(z0 - 0.5 * 9.81 * t**2, rel=1e-12)
    assert sim.field("velocity")[0, -1] == pytest.approx(-9.81 * t, rel=1e-12)
    # and the energy bookkeeping is exact too: E_kin + E_pot constant
    e = total_energy(obs)
    assert np.abs(e - e[0]).max() < 1e-9 * abs(e[0])


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_the_wall_distance_is_the_sum_over_the_axes_bit_for_bit(dim):
    """collide._dot_off, written out for 2D and 3D, is the loop s = 0.0; s += (a_k - p_k) n_k
    to the last bit (the sign of a zero too): the side of a wall a particle is on,
    and every contact, decide exactly as with the loop.  Values of every scale,
    zeros of both signs, and points on the plane."""
    from sphrun.engine.collide import _dot_off

    rng = np.random.default_rng(dim)
    n = 400
    a = rng.normal(size=(n, dim)) * 10.0 ** rng.integers(-8, 4, size=(n, dim))
    a[::7] = 0.0
    a[3::7] = -0.0
    p = np.vstack([rng.normal(size=(5, dim)), a[:3], np.zeros((1, dim))])
    nrm = rng.normal(size=(p.shape[0], dim))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    nrm[-1] = -0.0
    for i in range(n):
        for w in range(p.shape[0]):
            s = 0.0
            for k in range(dim):
                s += (a[i, k] - p[w, k]) * nrm[w, k]
            assert np.float64(_dot_off(a, i, p, w, nrm, dim)).tobytes() == np.float64(s).tobytes(), (i, w)


@pytest.mark.parametrize("e", [1.0, 0.6, 0.0])
def test_bounce_on_a_plane_with_restitution(e):
    """Drop from h0 onto a plane: rebound speed = e * impact speed, so the
    rebound height is e^2 h0 (within 1 % of h0 at this dt)."""
    h0 = 0.5
    data = scene(2, particles__blocks=[{"kind": "points", "positions": [[0.5, h0]]}],
                 physics={"gravity": [0.0, -9.81]},
                 boundaries=[{"kind": "plane", "point": [0, 0], "normal": [0, 1],
                              "response": {"restitution": e, "friction": 0.0}}],
                 time={"end": 0.7, "dt": 1e-4})
    # impact at t = sqrt(2 h0 / g) = 0.319 s; rebound apex e^2 h0 at 0.319 (1 + e) <= 0.64 s
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    heights = []
    while sim.time < 0.7 - 1e-12:
        sim.advance(0.7, 1)
        heights.append(sim.field("position")[0, 1])
    heights = np.array(heights)
    after = heights[int(0.33 / 1e-4):]
    assert heights.min() >= 0.0
    assert after.max() == pytest.approx(e**2 * h0, abs=0.01 * h0)


def test_buoyancy_and_push_act_as_stated():
    """A hot particle accelerates against gravity at beta (T - T0) g - g; a push adds
    its acceleration only inside its box and time window."""
    data = scene(2, particles__blocks=[{"kind": "points", "positions": [[0.5, 0.5]], "temperature": 393.15},
                                       {"kind": "points", "positions": [[1.5, 0.5]], "temperature": 293.15}],
                 physics={"gravity": [0.0, -9.81], "buoyancy": {"beta": 0.02, "T0": 293.15},
                          "external_forces": [{"lo": [1.0, 0.0], "hi": [2.0, 1.0], "t_start": 0.0, "t_end": 0.1,
                                               "acceleration": [3.0, 0.0]}]},
                 time={"end": 0.2, "dt": 1e-3})
    sim, obs = simulate(data)
    v = sim.field("velocity")
    # particle 0: a_y = -9.81 + 0.02 * 100 * 9.81 = +9.81
    assert v[0, 1] == pytest.approx(9.81 * 0.2, rel=1e-9)
    assert v[0, 0] == 0.0
    # particle 1: T = T0, falls at g; pushed at 3 m/s^2 for 0.1 s only
    assert v[1, 1] == pytest.approx(-9.81 * 0.2, rel=1e-9)
    assert v[1, 0] == pytest.approx(0.3, abs=3e-3)


def test_summation_density_on_a_lattice_is_rho0():
    """Interior particles of a lattice with m = rho0 dx^D get rho = rho0 within 1 %."""
    data = scene(2, physics={"density": "summation"}, particles__blocks__0__hi=[1.0, 1.0])
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    x = sim.field("position")
    rho = sim.field("density")
    inner = np.all((x > 0.3) & (x < 0.7), axis=1)
    assert np.abs(rho[inner] / 1000.0 - 1).max() < 0.01


# ---------------------------------------------------------------- boundaries
def _inside_polygon(pts, poly):
    from matplotlib.path import Path as MPath

    return MPath(poly).contains_points(pts)


def test_no_particle_leaves_a_closed_container_or_enters_an_obstacle():
    """Fast particles in a 2D box with a funnel and a pivot: none leaves the box,
    none enters the pivot wedge, none crosses a funnel wall."""
    data = scene(2, particles__spacing=0.05, kernel__hdx=1.3,
                 particles__blocks=[{"kind": "random", "lo": [0.05, 0.55], "hi": [0.95, 0.95], "count": 150,
                                     "perturb": {"velocity": 3.0}}],
                 domain={"lo": [0.0, 0.0], "hi": [1.0, 1.0]},
                 material__eos__c0=30.0,
                 physics={"gravity": [0.0, -9.81]},
                 boundaries=[{"kind": "box", "lo": [0.0, 0.0], "hi": [1.0, 1.0], "response": {"restitution": 0.8}},
                             {"kind": "funnel", "axis": [0.5], "top": 0.9, "bottom": 0.5, "top_half_width": 0.4,
                              "bottom_half_width": 0.08},
                             {"kind": "pivot", "axis": [0.5], "apex": 0.3, "base": 0.0, "half_width": 0.2}],
                 time={"end": 0.4})
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    wedge = [[0.3, 0.0], [0.5, 0.3], [0.7, 0.0]]
    # funnel walls as the line x = 0.5 -/+ (0.08 + 0.32 (y - 0.5) / 0.4); track each particle's side
    def side(x):
        hw = 0.08 + 0.8 * (x[:, 1] - 0.5)
        within = (x[:, 1] > 0.5) & (x[:, 1] < 0.9)
        return np.where(within, np.sign(np.abs(x[:, 0] - 0.5) - hw), 0)

    prev = side(sim.field("position"))
    while sim.time < cfg.time.end - 1e-12:
        rep = sim.advance(cfg.time.end, 5)
        assert rep.status == L.S_OK
        x = sim.field("position")
        assert np.all((x >= 0) & (x <= 1))
        assert not _inside_polygon(x, wedge).any()
        s = side(x)
        both = (s != 0) & (prev != 0)
        assert np.all(s[both] == prev[both]), "a particle crossed a funnel wall"
        prev = np.where(s != 0, s, prev)
    assert sim.step > 100


def test_3d_box_keeps_everything_in():
    data = scene(3, particles__spacing=0.1,
                 particles__blocks=[{"kind": "random", "lo": [0.1, 0.1, 0.1], "hi": [0.9, 0.9, 0.9], "count": 80,
                                     "perturb": {"velocity": 4.0}}],
                 domain={"lo": [0.0] * 3, "hi": [1.0] * 3}, material__eos__c0=40.0,
                 physics={"density": "summation"},
                 boundaries=[{"kind": "box", "lo": [0.0] * 3, "hi": [1.0] * 3, "response": {"restitution": 1.0}},
                             {"kind": "funnel", "axis": [0.5, 0.5], "top": 0.8, "bottom": 0.3,
                              "top_half_width": 0.3, "bottom_half_width": 0.1}],
                 time={"end": 0.2})
    sim, obs = simulate(data)
    x = sim.field("position")
    assert np.all((x >= 0) & (x <= 1))


# ---------------------------------------------------------------- determinism
def test_same_result_with_one_and_two_threads():
    data = scene(2, particles__blocks__0__perturb={"velocity": 0.5, "pressure": 0.02}, time__end=0.02,
                 physics={"gravity": [0, -9.81]},
                 boundaries=[{"kind": "box", "lo": [-1, -1], "hi": [2, 2]}])
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a, oa = simulate(data)
        numba.set_num_threads(max(2, old) if numba.config.NUMBA_NUM_THREADS >= 2 else 1)
        b, ob = simulate(data)
    finally:
        numba.set_num_threads(old)
    assert np.array_equal(a.field("position"), b.field("position"))
    assert np.array_equal(a.field("velocity"), b.field("velocity"))
    assert np.array_equal(oa, ob)


def test_particles_never_enter_a_3d_pivot_standing_on_the_floor():
    """Fluid poured on a pyramid whose base rests on the floor: particles sliding
    along the floor under its edges are pushed out (point/plane test), so none is
    ever inside the pyramid, and none goes through the floor."""
    data = scene(3, particles__spacing=0.05,
                 particles__blocks=[{"kind": "lattice", "lo": [0.3, 0.3, 0.45], "hi": [0.7, 0.7, 0.6]}],
                 domain={"lo": [0.0] * 3, "hi": [1.0] * 3}, material__eos__c0=30.0,
                 physics={"gravity": [0, 0, -9.81], "artificial_viscosity": {"alpha": 0.1, "beta": 0.0}},
                 boundaries=[{"kind": "pivot", "axis": [0.5, 0.5], "apex": 0.35, "base": 0.0, "half_width": 0.25,
                              "response": {"restitution": 0.2, "friction": 0.1}},
                             {"kind": "box", "lo": [0.0] * 3, "hi": [1.0] * 3,
                              "response": {"restitution": 0.2, "friction": 0.1}}],
                 time={"end": 0.6})
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    while sim.time < cfg.time.end - 1e-12:
        rep = sim.advance(cfg.time.end, 20)
        assert rep.status == L.S_OK
        x = sim.field("position")
        hw = 0.25 * (0.35 - x[:, 2]) / 0.35
        inside = (x[:, 2] < 0.35) & (np.abs(x[:, 0] - 0.5) < hw - 1e-9) & (np.abs(x[:, 1] - 0.5) < hw - 1e-9)
        assert not inside.any(), x[inside][:3]
        assert np.all(x[:, 2] >= 0.0)
    # the fluid reached the floor around the pivot
    assert np.sum(x[:, 2] < 0.1) > 0.3 * sim.n
