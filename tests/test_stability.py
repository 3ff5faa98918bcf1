"""Numerical stability at the extremes: stable behaviour or a clean `unstable`
verdict with the right reason, never a crash or a hang."""

import numpy as np
import pytest

import sphrun
from sphrun import verdict as V
from sphrun.stability import first_unstable, parse_vary, stability_map

from conftest import ROOT, cfg_of, scene

CLEAN = {"completed", "stopped", "unstable"}  # stopped: at a step cap


def _run(tmp_path, data, name="r", **kw):
    res = sphrun.run(cfg_of(data), tmp_path / name, **kw)
    assert res.status in CLEAN
    if res.status == "unstable":
        assert res.reason and res.failed_step is not None
    return res


# -------------------------------------------------------------- the verdict
def test_one_verdict_for_reports_and_maps():
    """The rules in words, the checks in order, and a stiff gas held to the density bound (an ideal gas not)."""
    tait = cfg_of(scene(2))
    ideal = cfg_of(scene(2, material__eos={"kind": "ideal_gas", "gamma": 1.4}, physics={"energy_equation": True}))
    assert list(V.VERDICT_RULES) == ["completed", "finite", "cfl", "energy", "density", "escaped"]
    assert V.VERDICT_RULES["energy"] == "energy growth (E_end - E_0)/scale <= 0.01"
    assert V.VERDICT_RULES["density"].startswith("max |rho - rho0|/rho0 <= 0.20 (stiff gas only")
    bad = dict(status="completed", max_cfl=tait.checks.cfl_max * 2, energy_drift=0.02, max_density_deviation=0.3)
    summary_only = V.checks(tait, **bad)  # what a stability map knows of a point
    assert list(summary_only) == ["completed", "cfl", "energy", "density"]
    assert V.verdict(summary_only) == "NOT stable: CFL above its bound, energy grew, density deviation > 20 %"
    assert V.failures(summary_only) == ["CFL above its bound", "energy grew", "density deviation > 20 %"]
    assert V.checks(ideal, **bad)["density"] is True
    full = V.checks(tait, **{**bad, "max_cfl": 0.0, "energy_drift": -0.5}, finite=True, escaped=2)
    assert V.verdict(full) == "NOT stable: density deviation > 20 %, particles escaped" and not V.is_stable(full)
    good = V.checks(tait, status="completed", max_cfl=0.0, energy_drift=0.01, max_density_deviation=0.2,
                    finite=True, escaped=0)
    assert V.is_stable(good) and V.verdict(good) == "stable"
    assert V.verdict(V.checks(tait, **{**bad, "status": "unstable"})).startswith("NOT stable: not completed, CFL above")
    assert V.energy_drift(np.array([1.0, 4.0]), np.array([2.0, 2.0]), np.array([-1.0, -1.0])) == (0.75, 3.0)


# -------------------------------------------------------------- particle count
def test_one_particle_no_neighbours(tmp_path):
    res = _run(tmp_path, scene(3, particles__blocks=[{"kind": "points", "positions": [[0.5, 0.5, 0.5]]}]))
    assert res.status == "completed" and res.mean_neighbours == 0
    assert sphrun.load(tmp_path / "r").position[-1].tolist() == [[0.5, 0.5, 0.5]]


def test_one_pair_pushes_apart_symmetrically(tmp_path):
    """Two particles closer than rho0 spacing: equal and opposite accelerations."""
    data = scene(2, particles__blocks=[{"kind": "points", "positions": [[0.45, 0.5], [0.55, 0.5]],
                                        "density": 1010.0}], time__end=0.05)
    res = _run(tmp_path, data)
    x = sphrun.load(tmp_path / "r").position[-1]
    assert res.status == "completed" and res.mean_neighbours == 1
    assert x[1, 0] - x[0, 0] > 0.1  # pushed apart
    assert x[0, 0] + x[1, 0] == pytest.approx(1.0, abs=1e-12)  # symmetric about the centre
    assert res.momentum_drift < 1e-12


def test_paper_smallest_and_a_large_scene(tmp_path):
    res = sphrun.run(sphrun.load_config(ROOT / "configs/paper/stability_10.yaml", {"time.end": 0.2}), tmp_path / "s")
    assert res.status == "completed"
    big = scene(2, particles__spacing=1.0 / 316, time__end=1e-3)  # ~10^5 particles
    res = _run(tmp_path, big, "big", max_steps=2)
    assert res.particles > 99_000 and res.status == "stopped" and res.mean_neighbours > 15


# -------------------------------------------------------------- time step
def test_cfl_map_flags_large_courant_numbers_and_keeps_the_default(tmp_path):
    cfg = ROOT / "configs/paper/stability_100.yaml"
    points = stability_map(cfg, parse_vary(["time.cfl=0.05,0.25,1.0,2.0"]), tmp_path / "map",
                           overrides={"time.end": 0.3})
    by = {p.values["time.cfl"]: p for p in points}
    assert by[0.05].stable and by[0.25].stable  # the shipped default is 0.25
    assert not by[2.0].stable and not by[1.0].stable
    assert first_unstable(points, "time.cfl") <= 1.0  # flagged well before 2
    assert (tmp_path / "map" / "stability.png").exists() and (tmp_path / "map" / "stability.csv").exists()
    # and the report's index shows the map
    from sphrun.report import find_maps, write_index

    files = write_index([], tmp_path, maps=find_maps([tmp_path]))
    assert "Stability maps" in files[0].read_text()
    assert files[1].read_text().count("data:image/png;base64,") == 1


def test_fixed_dt_far_too_large_is_unstable_with_a_reason_and_warned(tmp_path):
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.05}, time={"end": 1.0, "dt": 0.05},
                 physics={"artificial_viscosity": None})
    res = _run(tmp_path, data)
    assert res.status == "unstable"
    assert any("exceeds the convective limit" in w for w in res.warnings)


def test_energy_growth_check_stops_before_the_blow_up(tmp_path):
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.05}, time={"end": 1.0, "cfl": 1.5},
                 physics={"artificial_viscosity": None}, checks={"energy_growth": 0.01})
    res = _run(tmp_path, data)
    assert res.status == "unstable" and "energy grew" in res.reason


def test_checks_can_warn_instead_of_stop(tmp_path):
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.05}, time={"end": 0.2, "dt": 0.01},
                 physics={"artificial_viscosity": None}, checks={"cfl_max": 1e-3, "warn": ["cfl"]})
    res = _run(tmp_path, data)
    assert res.steps > 1
    assert any("CFL number above its bound" in w and "warn" in w for w in res.warnings)
    strict = _run(tmp_path, {**data, "checks": {"cfl_max": 1e-3}}, "strict")
    assert strict.status == "unstable" and "CFL" in strict.reason
    assert strict.steps < res.steps


# -------------------------------------------------------------- stiffness, viscosity
@pytest.mark.parametrize("gamma", [1.0, 7.0])
@pytest.mark.parametrize("c0_factor", [5.0, 100.0])
def test_stiffness_range(tmp_path, gamma, c0_factor):
    """Drop under gravity, c0 from 5 to 100 times the expected speed ~ sqrt(2 g H)."""
    u = (2 * 9.81 * 0.5) ** 0.5
    data = scene(2, material__eos={"kind": "tait", "c0": c0_factor * u, "gamma": gamma},
                 physics={"gravity": [0, -9.81]}, domain={"lo": [0.0, 0.0], "hi": [2.0, 2.0]},
                 particles__blocks__0__lo=[0.0, 0.0], particles__blocks__0__hi=[0.5, 0.5],
                 particles__spacing=0.05, boundaries=[{"kind": "box", "lo": [0, 0], "hi": [2, 2]}],
                 time__end=0.1)
    res = _run(tmp_path, data)
    assert res.status == "completed"
    assert res.max_density_deviation < (0.3 if c0_factor == 5.0 else 0.01)


@pytest.mark.parametrize("av", [None, {"alpha": 0.0, "beta": 0.0}, {"alpha": 50.0, "beta": 100.0}])
def test_viscosity_extremes_end_cleanly(tmp_path, av):
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.05, "velocity": 0.5}, time__end=0.2,
                 physics={"artificial_viscosity": av})
    res = _run(tmp_path, data)
    assert np.isfinite(res.energy_drift)


# -------------------------------------------------------------- geometry
def test_degenerate_geometry(tmp_path):
    """All particles in one cell, two at identical coordinates, some exactly on
    cell edges, on a boundary plane and at the domain corner: no NaN, clean end."""
    pts = [[0.0, 0.0], [0.0, 0.0], [0.26, 0.26], [0.52, 0.0], [0.1, 0.1], [0.11, 0.1], [0.1, 0.11]]
    data = scene(2, domain={"lo": [0.0, 0.0], "hi": [1.04, 1.04]},
                 particles__blocks=[{"kind": "points", "positions": pts}],
                 boundaries=[{"kind": "box", "lo": [0.0, 0.0], "hi": [1.04, 1.04]}], time__end=0.05)
    res = _run(tmp_path, data)
    tr = sphrun.load(tmp_path / "r")
    assert np.all(np.isfinite(tr.position)) and np.all(np.isfinite(tr.density))
    assert res.status == "completed"
    assert np.all(tr.position[-1] >= 0.0)


def test_all_particles_in_one_cell(tmp_path):
    """Twenty particles packed inside one cell (spacing 0.1, cells of 2h = 0.26):
    they repel violently; the run ends completed or cleanly unstable, with finite data."""
    data = scene(2, particles__blocks=[{"kind": "random", "lo": [0.5, 0.5], "hi": [0.55, 0.55], "count": 20}],
                 physics={"density": "summation"}, time__end=0.05)
    res = _run(tmp_path, data)
    tr = sphrun.load(tmp_path / "r")
    assert np.all(np.isfinite(tr.position)) and res.mean_neighbours > 0


# -------------------------------------------------------------- long runs
def test_long_run_energy_drift(tmp_path):
    """The 100-particle stiff-gas stability run over 10^5 steps: total energy
    drifts by less than 1e-6 of its scale."""
    cfg = sphrun.load_config(ROOT / "configs/paper/stability_100.yaml",
                             {"time.end": 1000.0, "output.frames": 10})
    res = sphrun.run(cfg, tmp_path / "long", max_steps=100_000)
    assert res.steps == 100_000 and res.status == "stopped"
    assert abs(res.energy_drift) < 1e-6, res.energy_drift
