"""Mirror walls (ghost particles): next to a mirror wall the flow is the scene
mirrored across it.  A gas shocked against the wall is the left half of two
colliding streams, to round-off; a gas at rest in a box of mirror walls stays
at rest with the bulk density up to the walls and into the corners."""

import copy

import numpy as np
import pytest
import yaml

import sphrun
from sphrun import validation as V
from sphrun.errors import ConfigError

from conftest import cfg_of


def wall_shock(kind: str, dx: float = 0.002, end: float = 0.2) -> dict:
    """The shipped wall-shock case at spacing dx until ``end``: ``mirror`` (as shipped),
    ``plane`` (the same wall without images: particles bounce off it) or ``collide``
    (no wall at x = 0: the stream meets its mirror image, a second stream at u = -1;
    planes far off at -+0.9 that no particle reaches)."""
    d = yaml.safe_load(V.case("wall_shock").config.read_text())
    d["particles"]["spacing"] = dx
    d["time"]["end"] = end
    d["output"]["frames"] = 2
    if kind == "plane":
        d["boundaries"][0]["mirror"] = False
    elif kind == "collide":
        left = d["particles"]["blocks"][0]
        d["particles"]["blocks"].append({**copy.deepcopy(left), "lo": [0.0], "hi": [0.8], "velocity": [-1.0]})
        d["domain"] = {"lo": [-1.0], "hi": [1.0]}
        d["boundaries"] = [{"kind": "plane", "point": [-0.9], "normal": [1.0], "response": {"restitution": 1.0}},
                           {"kind": "plane", "point": [0.9], "normal": [-1.0], "response": {"restitution": 1.0}}]
    return d


def _left_half(run):
    """Position, density and thermal energy of the particles at x <= 0, last frame, by x."""
    x = run.position[-1][:, 0]
    sel = np.nonzero(x <= 0.0)[0]
    o = sel[np.argsort(x[sel])]
    return x[o], run.density[-1][o], run.fields["internal_energy"][-1][o]


def test_a_mirror_wall_is_the_mirrored_flow_and_a_bare_plane_is_not(tmp_path):
    """The wall shock against a mirror wall equals the left half of the two colliding
    streams (the same particles, the images in place of the right-hand stream) to
    round-off: positions, densities and energies to 1e-9 relative.  The same wall
    without images (a bare plane) leaves the gas at the wall at half the density
    or less.  The mirror run's shock is where the exact solution puts it and the
    plateau is at rho* = 6."""
    runs = {k: sphrun.run(cfg_of(wall_shock(k)), tmp_path / k) for k in ("mirror", "collide", "plane")}
    assert all(r.status == "completed" for r in runs.values())
    tr = {k: sphrun.load(tmp_path / k) for k in runs}
    xm, rm, em = _left_half(tr["mirror"])
    xc, rc, ec = _left_half(tr["collide"])
    assert xm.size == xc.size == tr["mirror"].n
    assert np.max(np.abs(xm - xc)) < 1e-9
    assert np.max(np.abs(rm - rc) / rc) < 1e-9
    assert np.max(np.abs(em - ec) / np.maximum(ec, 1e-3)) < 1e-9
    err, d = V.wall_shock_error(tr["mirror"], V.C.parse_config(wall_shock("mirror")))
    assert abs(d["shock_position"] - d["shock_position_exact"]) < 2 * 0.002
    assert d["post_shock_density"] == pytest.approx(6.0, rel=1e-4)
    plateau = (xm > d["shock_position_exact"] + 0.005) & (xm < -0.01)
    assert np.all(np.abs(rm[plateau] / 6.0 - 1.0) < 0.01)
    _, dp = V.wall_shock_error(tr["plane"], V.C.parse_config(wall_shock("plane")))
    assert dp["wall_density_dip"] > 0.5 > 0.2 > d["wall_density_dip"]


def box_at_rest(mirror: bool) -> dict:
    return {"name": "box", "dimension": 2, "domain": {"lo": [-0.1, -0.1], "hi": [1.1, 1.1]},
            "particles": {"spacing": 0.1, "blocks": [
                {"kind": "lattice", "lo": [0.0, 0.0], "hi": [1.0, 1.0], "density": 1.0, "pressure": 1.0}]},
            "kernel": {"kind": "cubic_spline", "hdx": 1.3},
            "material": {"rho0": 1.0, "eos": {"kind": "ideal_gas", "gamma": 1.4}},
            "physics": {"density": "summation", "energy_equation": True,
                        "artificial_viscosity": {"alpha": 1.0, "beta": 2.0}},
            "boundaries": [{"kind": "box", "lo": [0.0, 0.0], "hi": [1.0, 1.0], "response": {"restitution": 1.0},
                            "mirror": mirror}],
            "time": {"end": 0.2}, "output": {"frames": 2}}


def test_a_gas_at_rest_in_a_box_of_mirror_walls_stays_at_rest_with_the_bulk_density(tmp_path):
    """A lattice of gas at rest filling a box of mirror walls: every particle, at a
    face or in a corner (where the images in both faces and across the corner
    complete its neighbourhood), has the density of the infinite lattice,
    m sum_j W(r_ij) over a lattice that does not end (summed here in numpy), to
    1e-12; and nothing moves (|u| below 1e-12 of the sound speed).  A bare box
    would cut the kernel: its corner particle's sum is 58 % of that."""
    sphrun.run(cfg_of(box_at_rest(True)), tmp_path / "mirror")
    tr = sphrun.load(tmp_path / "mirror")
    dx, hdx = 0.1, 1.3
    h = hdx * dx
    g = (np.arange(-6, 16) + 0.5) * dx
    X, Y = np.meshgrid(g, g)
    q = np.hypot(X - 0.05, Y - 0.05).ravel() / h  # from the corner particle at (dx/2, dx/2)
    w = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))
    infinite = tr.mass[0] * 10.0 / (7.0 * np.pi * h * h) * w.sum()
    assert np.abs(tr.density / infinite - 1.0).max() < 1e-12
    c = np.sqrt(1.4 * 1.0 / 1.0)
    assert np.abs(tr.velocity).max() < 1e-12 * c
    assert np.abs(tr.position[-1] - tr.position[0]).max() < 1e-12
    inside = (X.ravel() > 0) & (Y.ravel() > 0)
    assert 0.5 < w[inside].sum() / w.sum() < 0.6


def test_water_at_rest_in_a_box_of_mirror_walls_keeps_the_exact_hydrostatic_pressure(tmp_path):
    """A Tait column 1 m deep in a box of mirror walls, under gravity, settles for
    1 s: its pressure, over every particle (the first layer at the floor, the walls
    and the corners included: the images complete their kernels), is the exact Tait
    profile to 2 % in L2 (the shipped hydrostatic tank's target, which boundary
    particles meet only beyond the first layer), and nothing moves more than 0.01
    of a spacing.  The images carry the hydrostatic difference to their particle,
    p_j' = p_j + rho_j g . (x_j' - x_j); with the particle's own pressure instead
    the error is 2.9 % and the particles move four times as far."""
    d = {"name": "tank", "dimension": 2, "domain": {"lo": [-0.2, -0.2], "hi": [1.2, 1.5]},
         "particles": {"spacing": 0.05, "blocks": [
             {"kind": "lattice", "lo": [0.0, 0.0], "hi": [1.0, 1.0], "hydrostatic": True}]},
         "kernel": {"hdx": 1.3},
         "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 40.0, "gamma": 7.0}},
         "physics": {"gravity": [0.0, -9.81], "artificial_viscosity": {"alpha": 0.5, "beta": 0.0}},
         "boundaries": [{"kind": "box", "lo": [0.0, 0.0], "hi": [1.0, 1.4], "mirror": True}],
         "time": {"end": 1.0}, "output": {"frames": 2}}
    cfg = cfg_of(d)
    sphrun.run(cfg, tmp_path / "tank")
    tr = sphrun.load(tmp_path / "tank")
    assert tr.status == "completed"
    x, p = tr.position[-1], tr.pressure[-1]
    exact = V._tank_exact(cfg, x[:, 1])
    assert np.sqrt(np.sum((p - exact) ** 2) / np.sum(exact**2)) < 0.02
    assert np.abs(x - tr.position[0]).max() < 0.01 * 0.05


@pytest.mark.parametrize("physics, periodic, walls, message", [
    ({"shifting": {"coefficient": 2.0}}, None, False, "mirror walls do not combine with physics.shifting"),
    ({}, [True, False], False, "a mirror wall across a periodic axis"),
    ({"gravity": [0.0, -9.81]}, None, False, "a mirror wall across gravity in an ideal gas"),
    ({}, None, True, "mirror walls do not combine with boundary particles (particles.blocks.1.boundary)"),
])
def test_mirror_walls_refuse_what_they_do_not_support(physics, periodic, walls, message):
    d = box_at_rest(True)
    if "gravity" not in physics:  # a Tait fluid's images carry the hydrostatic part; a gas's do not
        d["material"] = {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 10.0, "gamma": 7.0}}
        d["particles"]["blocks"][0].pop("pressure")
    d["physics"] = {"artificial_viscosity": {"alpha": 0.1}, **physics}
    if "gravity" in physics:
        d["physics"].update(density="summation", energy_equation=True)
    if walls:
        d["particles"]["blocks"].append({"kind": "lattice", "lo": [-0.1, -0.1], "hi": [1.1, 0.0], "boundary": True})
    if periodic:
        d["domain"]["periodic"] = periodic
        d["domain"]["lo"], d["domain"]["hi"] = [0.0, -0.1], [1.0, 1.1]
    with pytest.raises(ConfigError) as e:
        cfg_of(d)
    assert "boundaries.0.mirror" in str(e.value) and message in str(e.value)


def test_a_mirror_wall_across_gravity_refuses_the_grad_h_terms():
    """The images' hydrostatic pressure p_j'/rho_j'^2 has no grad-h factor Omega."""
    d = box_at_rest(True)
    d["material"] = {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 10.0, "gamma": 7.0}}
    d["particles"]["blocks"][0].pop("pressure")
    d["kernel"] = {"kind": "cubic_spline", "hdx": 1.3, "adaptive": True, "grad_h": True}
    d["physics"] = {"density": "summation", "gravity": [0.0, -9.81], "artificial_viscosity": {"alpha": 0.1}}
    with pytest.raises(ConfigError, match="boundaries.0.mirror.*a mirror wall across gravity with kernel.grad_h"):
        cfg_of(d)


def test_mirror_images_of_a_box_are_the_reflections_and_their_corner_compositions():
    """A 3D box of mirror faces: 6 reflections, 12 edge and 8 corner compositions
    (opposite faces are parallel and never compose), each an isometry A A^T = I that
    maps the box onto a neighbouring copy: the box's centre goes to 26 distinct points
    at distances 1, sqrt(2) and sqrt(3) box widths; an image's walls are the planes it
    reflects in.  Two walls at 60 degrees get their single images only."""
    from sphrun.boundaries import mirror_images

    planes = [(np.array(q, float), np.array(n, float)) for d in range(3)
              for q, n in (([0.0] * 3, np.eye(3)[d]), ([1.0] * 3, -np.eye(3)[d]))]
    im = mirror_images(planes, 3)
    A, b, walls = im["image_map"], im["image_shift"], im["image_walls"]
    assert A.shape == (26, 3, 3) and b.shape == (26, 3) and walls.shape == (26, 3)
    assert np.allclose(np.einsum("kij,klj->kil", A, A), np.eye(3))
    centre = np.full(3, 0.5)
    images = np.einsum("kij,j->ki", A, centre) + b
    dist = np.sort(np.linalg.norm(images - centre, axis=1))
    assert np.allclose(dist, [1.0] * 6 + [np.sqrt(2.0)] * 12 + [np.sqrt(3.0)] * 8)
    assert len({tuple(np.round(p, 12)) for p in images}) == 26
    assert sorted((w >= 0).sum() for w in walls) == [1] * 6 + [2] * 12 + [3] * 8
    tilted = mirror_images([(np.zeros(2), np.array([1.0, 0.0])),
                            (np.zeros(2), np.array([0.5, np.sqrt(3.0) / 2.0]))], 2)
    assert tilted["image_map"].shape == (2, 2, 2)
