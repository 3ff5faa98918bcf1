"""The engine's Verlet list: every pair within the support is found at every
step, the list is rebuilt only when two particles may have moved a skin
apart, and the skin changes the sums' order, not the physics."""

import numpy as np
import pytest

from sphrun import layout as L
from sphrun.config import load_config
from sphrun.engine import bytes_per_particle
from sphrun.simulation import Simulation, neighbour_list_entries
from sphrun.neighbours import brute_force_lists
from sphrun.scenes import build_particles

from conftest import ROOT, cfg_of, scene


def _sim(data):
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    return sim


def _collapse(dim=2, **kw):
    """A column that collapses under gravity in a box: particles move several
    spacings, so the list must be rebuilt many times."""
    g = [0.0] * dim
    g[-1] = -9.81
    hi = [2.0] * (dim - 1) + [1.5]
    col = [0.4] * (dim - 1) + [0.8]
    return scene(dim, domain__lo=[0.0] * dim, domain__hi=hi, particles__spacing=0.05 if dim == 2 else 0.1,
                 particles__blocks=[{"kind": "lattice", "lo": [0.0] * dim, "hi": col}],
                 physics__gravity=g, physics__artificial_viscosity={"alpha": 0.1, "beta": 0.0},
                 material__eos={"kind": "tait", "c0": 30.0, "gamma": 7.0},
                 boundaries=[{"kind": "box", "lo": [0.0] * dim, "hi": hi}], time__end=10.0, **kw)


def _assert_counts_exact(sim, period=None):
    x = sim.S[0].astype(np.float64)
    want = np.array([len(s) for s in brute_force_lists(x, 2.0 * sim.h, period=period)])
    assert np.array_equal(sim.K[7], want)


@pytest.mark.parametrize("dim", [2, 3])
def test_every_pair_within_the_support_is_found_while_particles_move(dim):
    sim = _sim(_collapse(dim))
    rebuilt = 0
    x0 = sim.field("position")
    for _ in range(8):
        rep = sim.advance(1e9, 40)
        assert rep.status == L.S_OK
        rebuilt += int(rep.obs[:, L.O_REBUILT].sum())
        _assert_counts_exact(sim)
    moved = np.abs(sim.field("position") - x0).max()
    assert moved > 2.0 * sim.cfg.particles.spacing  # the column really collapsed
    assert 3 <= rebuilt < 320  # rebuilt when needed, not every step


def _lists_of(ns, nb, n):
    """Each particle's list, in its order (body.build_list: nb[ns[i]:ns[n + 1 + i]])."""
    return [nb[ns[i]:ns[n + 1 + i]].copy() for i in range(n)]


@pytest.mark.parametrize("dim", [2, 3])
def test_a_list_rebuilt_into_room_from_the_previous_counts_is_the_list_built_from_nothing(dim):
    """A rebuild in a run sizes each list from the particle's previous count and
    fills it in one pass (body.build_list, seeded); a list that outgrows its room
    is walked again into room after the others.  Seeded with the true counts,
    with none (every list outgrows its room) and with every other count zero,
    each particle's list is the one built from nothing (count, then fill), entry
    for entry and in the same order, and that is the brute-force set within
    support + skin."""
    sim = _sim(_collapse(dim))
    sim.advance(1e9, 40)
    M, G, prm, n = sim.engine, sim.G, sim.params, sim.n
    M._sort(sim.S, sim.B, G)  # binned and sorted at the current positions, into B
    x, cell = sim.B.x, sim.B.cell
    ns, xref = sim.ns, sim.xref
    nb = M.build_list(x, cell, G, ns, sim.nb, xref, prm, False)
    built = _lists_of(ns, nb, n)
    want = brute_force_lists(x, np.sqrt(prm.list2))
    assert [sorted(map(int, a)) for a in built] == [sorted(w) for w in want]  # (no entry twice)
    counts = ns[n + 1:2 * n + 1] - ns[:n]
    for seed in ("true", "none", "every other"):
        if seed != "true":
            ns[n + 1:2 * n + 1] = ns[:n] + np.where(np.arange(n) % 2 == 0, 0, counts) * (seed != "none")
        G.order[:] = np.arange(n)  # the new order is the old one
        nb = M.build_list(x, cell, G, ns, nb, xref, prm, True)
        moved = int((ns[:n] >= ns[n]).sum())  # lists placed after the others' room
        assert moved == {"true": 0, "none": n, "every other": (n + 1) // 2}[seed]
        assert all(np.array_equal(a, b) for a, b in zip(_lists_of(ns, nb, n), built)), seed


def test_periodic_pairs_are_found_across_the_seam_while_particles_move():
    """The Taylor-Green case (periodic in x and y, Wendland kernel, summation
    density, transport velocity) at a coarse spacing."""
    cfg = load_config(ROOT / "configs" / "validation" / "taylor_green.yaml",
                      {"particles.spacing": 0.05, "time.end": 10.0})
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    rebuilt = 0
    for _ in range(5):
        rep = sim.advance(1e9, 30)
        assert rep.status == L.S_OK
        rebuilt += int(rep.obs[:, L.O_REBUILT].sum())
        _assert_counts_exact(sim, period=[1.0, 1.0])
    assert rebuilt >= 2


def test_skin_changes_the_order_of_the_sums_not_the_physics():
    """With no skin the list is rebuilt (and the particles sorted) every step;
    with a skin of 0.3 it is reused.  The trajectories agree to round-off."""
    runs = {}
    for skin in (0.0, 0.3):
        sim = _sim(_collapse(2, run__neighbour_skin=skin))
        rep = sim.advance(1e9, 150)
        runs[skin] = (sim.field("position"), sim.field("velocity"), rep.obs[:, L.O_REBUILT].sum())
    assert runs[0.0][2] == 150
    assert runs[0.3][2] < 40
    scale = np.abs(runs[0.0][1]).max()
    assert np.abs(runs[0.0][0] - runs[0.3][0]).max() < 1e-9
    assert np.abs(runs[0.0][1] - runs[0.3][1]).max() < 1e-8 * scale


def test_list_memory_is_estimated_before_allocating():
    cfg = cfg_of(_collapse(2))
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    n = sim.n
    used = (sim.ns[n + 1:2 * n + 1] - sim.ns[:n] + 1).sum() / n  # entries and one spare slot per particle
    est = neighbour_list_entries(cfg)
    assert used <= est <= 2.0 * used  # enough for the lattice, not wildly more
    assert bytes_per_particle(sim.spec, est) - bytes_per_particle(sim.spec) == 4 * np.ceil(est)


def _drifting(velocity, dim=2):
    """A block without forces (no walls, no gravity, zero pressure at rho0) whose
    particles move with the given velocity formulas."""
    return scene(dim, domain__lo=[-10.0] * dim, domain__hi=[10.0] * dim,
                 particles__blocks=[{"kind": "lattice", "lo": [0.0] * dim, "hi": [1.0] * dim,
                                     "fields": {"velocity": velocity}}],
                 physics__artificial_viscosity=None, time__end=10.0, time__dt=1e-3)


def test_a_block_moving_as_one_keeps_its_list():
    """Uniform motion moves no particle relative to another: the list is never
    rebuilt (the largest displacement alone, the usual test, rebuilt it every
    skin/2 = 0.01 m here, 12 times over this run), and every pair is found."""
    sim = _sim(_drifting(["2.0", "1.0"]))
    skin = sim.cfg.run.neighbour_skin * 2.0 * sim.h
    x0 = sim.field("position")
    rep = sim.advance(1e9, 120)
    assert rep.status == L.S_OK
    moved = np.linalg.norm(sim.field("position") - x0, axis=1).min()
    assert moved > 6 * skin
    assert int(rep.obs[:, L.O_REBUILT].sum()) == 0
    _assert_counts_exact(sim)


def test_a_shear_flow_rebuilds_when_its_layers_have_moved_a_skin_apart():
    """u = U y over the block (particles from y0 to y1): the displacements span
    U (y1 - y0) t along x, so the list lasts while that is below the skin (the
    largest displacement alone: U y1 t < skin / 2).  Over T the rebuilds are
    U (y1 - y0) T / skin to within one, about half the count of the
    largest-displacement test, and every pair within the support is found.
    (100 particles, one of the engine's blocks: the local test of _moved_apart
    is the global one here; see the test of many blocks below.)"""
    U, steps, dt = 2.0, 150, 1e-3
    sim = _sim(_drifting([f"{U} * y", "0"]))
    skin = sim.cfg.run.neighbour_skin * 2.0 * sim.h
    y = sim.field("position")[:, 1]
    rebuilt = 0
    for _ in range(3):
        rep = sim.advance(1e9, steps // 3)
        assert rep.status == L.S_OK
        rebuilt += int(rep.obs[:, L.O_REBUILT].sum())
        _assert_counts_exact(sim)
    span = U * (y.max() - y.min()) * steps * dt  # the spread of the displacements along x at the end
    assert abs(rebuilt - span / skin) <= 1.0
    assert rebuilt < 0.6 * 2.0 * U * y.max() * steps * dt / skin


def _layers(blocks, spacing=0.02):
    """Drifting lattice blocks without forces in a domain that fits them closely
    (so the cells are those of the support, not of a large empty domain): each
    block (lo, hi, velocity formulas) is several reduction blocks of the engine."""
    data = _drifting(["0", "0"])
    data["domain"] = {"lo": [-0.5, -0.5], "hi": [1.5, 1.7]}
    data["particles"] = {"spacing": spacing, "blocks": [
        {"kind": "lattice", "lo": lo, "hi": hi, "fields": {"velocity": vel}} for lo, hi, vel in blocks]}
    return data


def test_a_shear_flow_of_many_blocks_keeps_its_list_while_the_layers_that_can_meet_have_not_moved_apart():
    """u = U y over 2,500 particles, five of the engine's reduction blocks (runs
    of the cell order, so bands of the flow): the displacements span U (y1 - y0) t,
    but two bands within reach of each other span about two fifths of that, so
    the list lasts about twice as long as the global test would keep it (the
    rebuilds are under 0.7 times U (y1 - y0) T / skin), and every pair within
    the support is found at every check."""
    U, dt = 2.0, 1e-3
    sim = _sim(_layers([([0.0, 0.0], [1.0, 1.0], [f"{U} * y", "0"])]))
    assert sim.n == 2500
    skin = sim.cfg.run.neighbour_skin * 2.0 * sim.h
    y = sim.field("position")[:, 1]
    rebuilt = 0
    for _ in range(30):
        rep = sim.advance(1e9, 5)
        assert rep.status == L.S_OK
        rebuilt += int(rep.obs[:, L.O_REBUILT].sum())
        _assert_counts_exact(sim)
    span = U * (y.max() - y.min()) * 150 * dt
    assert 3 <= rebuilt < 0.7 * span / skin


def test_layers_that_approach_each_other_rebuild_the_list_as_they_come_within_reach():
    """Two blocks of 32 x 32 particles (two reduction blocks each: the bands of
    one never hold particles of the other), 0.17 m apart, close at 2U.  The
    global box reaches the skin within two steps, but the bands of the two
    blocks are not within the list's radius of each other until about step 28,
    and nothing moves within a block: the list is kept until then and rebuilt
    from then on, and every pair within the support (those across the gap too,
    once it closes) is found at every step."""
    U, dt = 2.0, 1e-3
    sim = _sim(_layers([([0.0, 0.0], [0.64, 0.64], ["0", f"{U}"]), ([0.0, 0.79], [0.64, 1.43], ["0", f"-{U}"])]))
    assert sim.n == 2048
    radius = 2.0 * sim.h + sim.cfg.run.neighbour_skin * 2.0 * sim.h
    bottom = sim.field("position")[:, 1] < 0.7
    gaps, rebuilt = [], []
    for _ in range(40):
        y = sim.field("position")[:, 1]
        gaps.append(y[~bottom].min() - y[bottom].max())  # the gap at the step's start
        rep = sim.advance(1e9, 1)
        assert rep.status == L.S_OK
        rebuilt.append(int(rep.obs[:, L.O_REBUILT].sum()))
        _assert_counts_exact(sim)
    gaps, rebuilt = np.array(gaps), np.array(rebuilt)
    assert gaps[-1] < 2.0 * sim.h < radius < gaps[0] - 0.1  # the blocks came within the support of each other
    far = gaps > radius + 2 * 2.0 * U * dt  # (the test runs on the drifted positions: one step's closing)
    assert far.sum() >= 20 and rebuilt[far].sum() == 0
    assert rebuilt[~far].sum() >= 3
