"""Probes: Shepard interpolation of the fluid, its bias at walls and the free surface,
dry probes, the sampling schedule, the file layout, and that probes change nothing
else (frames bit-identical, resumes bit for bit)."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from types import SimpleNamespace

import h5py
import numpy as np
import pytest

import sphrun
from sphrun import h5layout as H
from sphrun.config import set_dotted
from sphrun.eos import tait_density, tait_hydrostatic_pressure
from sphrun.probes import ProbeSampler, Schedule, read_probes, sample, sample_points, shepard
from sphrun.kernels import CUBIC_SPLINE, w as kernel_w
from sphrun.runner import resume

from conftest import cfg_of, scene, write_yaml

SPHRUN = [sys.executable, "-m", "sphrun.cli"]

# A small hydrostatic tank (sphrun/configs/validation/hydrostatic_tank.yaml shrunk to
# 0.3 m x 0.3 m, 225 fluid particles, the same engine variant): water at rest from the
# exact Tait profile, floor and side walls of three layers of boundary particles.
WIDTH = DEPTH = 0.3
DX = 0.02
HDX = 1.3
RHO0, C0, GAMMA, G = 1000.0, 40.0, 7.0, 9.81
P0 = RHO0 * C0**2 / GAMMA
END = 0.05
EVERY = 0.0025

PROBES = [
    {"name": "mid", "at": [0.15, 0.1], "every": EVERY},      # depth 0.2 m: a full support, between two rows
    {"name": "floor", "at": [0.15, 0.01], "every": EVERY},   # the first fluid row: support cut by the floor
    {"name": "surface", "at": [0.15, 0.29], "every": EVERY},  # the top row: support cut by the free surface
    {"name": "rho", "quantity": "density", "at": [0.15, 0.1], "every": EVERY},
    {"name": "u", "quantity": "velocity", "at": [0.15, 0.15], "span": [0.2, 0.0], "points": 5, "every": 0.004},
    {"name": "dry", "at": [0.15, 0.5]},  # 0.2 m above the water; default every = end/1000, below dt
]


def tank(probes=PROBES, **over):
    t = 3 * DX
    data = {
        "name": "probe_tank", "dimension": 2,
        "domain": {"lo": [-0.1, -0.1], "hi": [WIDTH + 0.1, DEPTH + 0.3]},
        "particles": {"spacing": DX, "blocks": [
            {"kind": "lattice", "lo": [0.0, 0.0], "hi": [WIDTH, DEPTH], "hydrostatic": True},
            {"kind": "lattice", "lo": [-t, -t], "hi": [WIDTH + t, 0.0], "boundary": True},
            {"kind": "lattice", "lo": [-t, 0.0], "hi": [0.0, DEPTH + 0.1], "boundary": True},
            {"kind": "lattice", "lo": [WIDTH, 0.0], "hi": [WIDTH + t, DEPTH + 0.1], "boundary": True}]},
        "kernel": {"hdx": HDX},
        "material": {"rho0": RHO0, "eos": {"kind": "tait", "c0": C0, "gamma": GAMMA}},
        "physics": {"gravity": [0.0, -G], "artificial_viscosity": {"alpha": 0.5, "beta": 0.0}},
        "time": {"end": END}, "output": {"frames": 2}, "probes": copy.deepcopy(probes),
    }
    for key, value in over.items():
        set_dotted(data, key.replace("__", "."), copy.deepcopy(value))
    return data


def _contents(path):
    """Every frame and observable dataset of a run, as bytes, and its probe groups."""
    out = {}
    with h5py.File(path / "trajectory.h5", "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name.split("/")[0] in ("particles", "observables"):
                out[name] = obj[...].tobytes()
        f.visititems(visit)
        probes = sorted(f[H.PROBES]) if H.PROBES in f else []
    return out, probes


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The tank with probes, the same without, and with probes stopped by max_steps and resumed."""
    root = tmp_path_factory.mktemp("probes")
    a = sphrun.run(cfg_of(tank()), root / "a")
    b = sphrun.run(cfg_of(tank(probes=[])), root / "b")
    c = sphrun.run(cfg_of(tank()), root / "c", max_steps=120)
    with h5py.File(root / "c" / "trajectory.h5", "r") as f:
        before = {"probe_steps": f["probes/mid/step"][...],
                  "frame_steps": f["particles/fluid/position/step"][...]}
    c2 = resume(root / "c")
    assert a.status == b.status == c2.status == "completed" and c.status == "stopped"
    return SimpleNamespace(root=root, a=a, b=b, c=c, c2=c2, before=before)


# ------------------------------------------------------------------ physics of the reading
def test_hydrostatic_pressure_and_its_bias_at_the_floor_and_the_surface(runs):
    """At t = 0 the particles hold the exact Tait column, so only the interpolation errs.
    Where the support is full and symmetric (mid: depth 0.2 m, halfway between two
    particle rows) Shepard's average of the (nearly linear) profile is exact: the probe
    reads the Tait pressure to 1e-4 and rho0 g d to within the Tait profile's own
    excess over it, eps/(2 gamma) with eps = rho0 g d / p0 (0.06 % here).  On the first
    row above the floor and the last row below the surface the boundary particles (or
    the air) are not in the sum: the fluid's weighted centroid moves into the water,
    up at the floor and down at the surface, so the probe reads low at the floor and
    high at the surface, by less than h |grad p| = h rho g (255 Pa)."""
    pr = sphrun.load(runs.root / "a").probes
    h = HDX * DX
    grad = tait_density(tait_hydrostatic_pressure(DEPTH, RHO0, P0, GAMMA, G), RHO0, P0, GAMMA) * G
    depth = {"mid": DEPTH - 0.1, "floor": DEPTH - 0.01, "surface": DEPTH - 0.29}
    got = {k: pr[k][1][0] for k in depth}
    exact = {k: float(tait_hydrostatic_pressure(d, RHO0, P0, GAMMA, G)) for k, d in depth.items()}
    d = depth["mid"]
    assert got["mid"] == pytest.approx(exact["mid"], rel=1e-4)
    eps = RHO0 * G * d / P0
    assert abs(got["mid"] - RHO0 * G * d) <= 1.1 * eps / (2 * GAMMA) * RHO0 * G * d
    assert -h * grad < got["floor"] - exact["floor"] < 0.0
    assert 0.0 < got["surface"] - exact["surface"] < h * grad
    # the density probe: the Tait density of that pressure, rho0 (1 + p/p0)^(1/gamma)
    assert pr["rho"][1][0] == pytest.approx(tait_density(exact["mid"], RHO0, P0, GAMMA), rel=1e-7)


def test_the_tank_stays_at_rest_and_hydrostatic(runs):
    """Over the run the column rings in its quarter-wave acoustic mode (period 4 H / c0
    = 0.03 s) while it settles on its boundary particles; the hydrostatic validation
    case allows the particles' pressure 2 % from the exact profile, and the interior
    interpolation adds no bias: the mid probe stays within 2.5 % of rho0 g d, and the
    velocity sensor (five points across the tank) reads a fluid at rest."""
    pr = sphrun.load(runs.root / "a").probes
    t, p = pr["mid"]
    assert len(t) == 21
    np.testing.assert_allclose(p, RHO0 * G * (DEPTH - 0.1), rtol=0.025)
    t, u = pr["u"]
    assert u.shape == (len(t), 2)
    assert np.all(u[0] == 0.0)                     # every particle starts at rest
    assert np.max(np.abs(u)) < 0.01                # m/s
    assert np.all(np.isfinite(pr["floor"][1])) and np.all(np.isfinite(pr["surface"][1]))


def test_a_sample_is_the_shepard_interpolation_of_that_steps_fluid(runs):
    """The sample at the final step equals the interpolation recomputed from the frame
    written at that step (fluid particles only, ids < fluid_particles)."""
    tr = sphrun.load(runs.root / "a")
    with h5py.File(runs.root / "a" / "trajectory.h5", "r") as f:
        steps = f["probes/mid/step"][...]
    assert steps[-1] == tr.step[-1]                 # t = end is a multiple of every
    nf = tr.fluid
    x, p, rho, m = tr.position[-1][:nf], tr.pressure[-1][:nf], tr.density[-1][:nf], tr.mass[:nf]
    want = shepard(np.array([[0.15, 0.1]]), x, m / rho, p, HDX * DX, 2, CUBIC_SPLINE)[0]
    assert tr.probes["mid"][1][-1] == pytest.approx(want, rel=1e-12)
    # with the boundary particles in the sum the floor probe would read otherwise
    xa, pa, ra = tr.position[-1], tr.pressure[-1], tr.density[-1]
    floor_all = shepard(np.array([[0.15, 0.01]]), xa, tr.mass / ra, pa, HDX * DX, 2, CUBIC_SPLINE)[0]
    assert abs(floor_all - tr.probes["floor"][1][-1]) > 1.0


def test_a_dry_probe_reads_nan_at_every_step(runs):
    """0.2 m above the water (more than 2h): no fluid in the support.  Its interval,
    end/1000 = 5e-5 s, is below dt, so it is sampled at every step, once."""
    with h5py.File(runs.root / "a" / "trajectory.h5", "r") as f:
        steps = f["probes/dry/step"][...]
        value = f["probes/dry/value"][...]
    assert np.array_equal(steps, np.arange(runs.a.steps + 1))
    assert np.all(np.isnan(value))


def test_samples_fall_on_the_first_step_at_or_after_each_multiple(runs):
    tr = sphrun.load(runs.root / "a")
    t_obs = tr.observables["time"]
    with h5py.File(runs.root / "a" / "trajectory.h5", "r") as f:
        steps, times = f["probes/mid/step"][...], f["probes/mid/time"][...]
    assert steps[0] == 0 and times[0] == 0.0
    assert np.array_equal(times, t_obs[steps])
    targets = EVERY * np.arange(1, len(steps))
    assert np.all(t_obs[steps[1:]] >= targets * (1 - 1e-12))
    assert np.all(t_obs[steps[1:] - 1] < targets * (1 - 1e-12))


# ------------------------------------------------------------------ nothing else changes
def test_frames_are_bit_identical_with_and_without_probes(runs):
    """The probe times are extra stop times for the engine, which never shortens a
    step to meet one: every frame and observable is the same, bit for bit."""
    with_p, names = _contents(runs.root / "a")
    without, none = _contents(runs.root / "b")
    assert names == sorted(p["name"] for p in PROBES) and none == []
    assert with_p.keys() == without.keys()
    for key in with_p:
        assert with_p[key] == without[key], key
    assert runs.a.steps == runs.b.steps


def test_resume_gives_the_same_probe_series_bit_for_bit(runs):
    """Stopped by max_steps at step 120, after the checkpoint of the first frame: the
    samples after that checkpoint's step are dropped on resume and taken again."""
    ck_step = int(runs.before["frame_steps"][-1])
    assert runs.before["probe_steps"].max() > ck_step  # there were samples to drop
    fa = h5py.File(runs.root / "a" / "trajectory.h5", "r")
    fc = h5py.File(runs.root / "c" / "trajectory.h5", "r")
    with fa, fc:
        for p in PROBES:
            for part in ("step", "time", "value"):
                got, want = fc[f"probes/{p['name']}/{part}"], fa[f"probes/{p['name']}/{part}"]
                assert got.shape == want.shape, (p["name"], part)
                assert got[...].tobytes() == want[...].tobytes(), (p["name"], part)
    frames_a, _ = _contents(runs.root / "a")
    frames_c, _ = _contents(runs.root / "c")
    for key in frames_a:
        assert frames_a[key] == frames_c[key], key
    assert runs.c2.probes == runs.a.probes


@pytest.mark.slow
def test_sigkill_then_resume_gives_the_same_probe_series(tmp_path):
    """Killed at a random frame: the samples up to the committed checkpoint were
    flushed with it, those after it are dropped, and the resumed series is the
    uninterrupted one, bit for bit."""
    import random
    import signal

    from conftest import wait_for_frames

    data = tank(time__end=0.5, output__frames=50)  # about 3100 steps: time to kill it half-way
    ref = sphrun.run(cfg_of(data), tmp_path / "ref")
    assert ref.status == "completed"
    out = tmp_path / "killed"
    proc = subprocess.Popen([*SPHRUN, "run", str(write_yaml(tmp_path / "s.yaml", data)), "-o", str(out), "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for_frames(out / "trajectory.h5", random.randint(2, 20))
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert sphrun.load(out).status == "running"     # killed before the end
    assert resume(out).status == "completed"
    with h5py.File(tmp_path / "ref" / "trajectory.h5", "r") as fa, h5py.File(out / "trajectory.h5", "r") as fc:
        for p in PROBES:
            for part in ("step", "time", "value"):
                name = f"probes/{p['name']}/{part}"
                assert fc[name][...].tobytes() == fa[name][...].tobytes(), name


# ------------------------------------------------------------------ the file and the API
def test_read_probes_and_load_round_trip_with_units(runs):
    out = runs.root / "a"
    from_dir = read_probes(out)
    with h5py.File(out / "trajectory.h5", "r") as f:
        from_file = read_probes(f)
        g = f["probes/u"]
        assert g.attrs["quantity"] == "velocity"
        assert list(g.attrs["at"]) == [0.15, 0.15] and list(g.attrs["span"]) == [0.2, 0.0]
        assert int(g.attrs["points"]) == 5 and float(g.attrs["every"]) == 0.004
        assert float(g.attrs["smoothing_length"]) == pytest.approx(HDX * DX)
        assert list(f["probes/mid"].attrs["span"]) == [0.0, 0.0]
        assert float(f["probes/dry"].attrs["every"]) == pytest.approx(END / 1000)
        units = {n: f[f"probes/{n}/value"].attrs["unit"] for n in f["probes"]}
        assert units == {"mid": "Pa", "floor": "Pa", "surface": "Pa", "rho": "kg m-3", "u": "m s-1", "dry": "Pa"}
        assert all(f[f"probes/{n}/time"].attrs["unit"] == "s" for n in f["probes"])
        assert f["probes/mid/step"].dtype == np.int64 and f["probes/mid/value"].dtype == np.float64
        assert "probes" not in f["observables"]
    loaded = sphrun.load(out).probes
    assert list(loaded) == [p["name"] for p in PROBES]  # the config's order
    for name in loaded:
        for got in (from_dir[name], from_file[name], read_probes(out / "trajectory.h5")[name]):
            assert np.array_equal(got[0], loaded[name][0])
            assert np.array_equal(got[1], loaded[name][1], equal_nan=True)
    assert loaded["mid"][1].shape == (21,) and loaded["u"][1].shape == (1 + int(END / 0.004), 2)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["probes"] == {n: len(loaded[n][0]) for n in loaded} == runs.a.probes
    assert sphrun.load(runs.root / "b").probes == {}


def test_report_draws_the_probes(runs, tmp_path):
    from sphrun.report import report_run

    files = report_run(runs.root / "a").files
    assert runs.root / "a" / "probes.png" in files
    assert (runs.root / "a" / "probes.png").stat().st_size > 1000
    assert "probes.png" in (runs.root / "a" / "report.md").read_text()
    assert not any(f.name == "probes.png" for f in report_run(runs.root / "b").files)


def test_info_lists_the_probes(runs):
    p = subprocess.run([*SPHRUN, "info", str(runs.root / "a")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "probes: mid 21 samples" in p.stdout


def test_probes_and_status_of_a_file_caught_mid_write_are_read_once_it_is_whole(runs, tmp_path):
    """A reader can open a running run's file between HDF5 recording a new end of
    file and the data that fills it going out ("truncated file").  ``sphrun info``
    reads the probes in a second open after ``load``; that open (and read_status)
    waits while the file changes, as load does, instead of a traceback.  Here the
    file's last 4 KiB are written back 512 bytes every 10 ms, as a writer would; a
    file that stays cut short is one DamagedTrajectory line."""
    import threading
    import time

    from sphrun.integrity import DamagedTrajectory
    from sphrun.io import read_status

    whole = runs.root / "a" / "trajectory.h5"
    data = whole.read_bytes()
    cut = len(data) - 4096
    want = read_probes(whole)

    def write_back(path):
        for k in range(cut, len(data), 512):
            time.sleep(0.01)
            with open(path, "r+b") as fh:
                fh.seek(k)
                fh.write(data[k:k + 512])

    for read in (read_probes, read_status):
        path = tmp_path / f"{read.__name__}.h5"
        path.write_bytes(data[:cut])
        writer = threading.Thread(target=write_back, args=(path,))
        writer.start()
        got = read(path)
        writer.join()
        assert path.read_bytes() == data
        if read is read_probes:
            assert list(got) == list(want) and all(np.array_equal(got[k][1], want[k][1], equal_nan=True)
                                                   for k in want)
        else:
            assert got == "completed"
        path.write_bytes(data[:cut])
        with pytest.raises(DamagedTrajectory, match="cannot read"):
            read(path)


@pytest.mark.parametrize("probes, over, key", [
    ([{"name": "a", "at": [0.1]}], {}, "probes.0.at"),
    ([{"name": "a", "at": [0.1, 0.1], "span": [0.1, 0.0, 0.0]}], {}, "probes.0.span"),
    ([{"name": "a", "at": [0.1, 0.1]}, {"name": "a", "at": [0.2, 0.1]}], {}, "probes.1.name"),
    ([{"name": "a", "at": [0.1, 2.0]}], {}, "probes.0.at"),
    ([{"name": "a", "quantity": "temperature", "at": [0.1, 0.1]}], {}, "probes.0.quantity"),
    ([{"name": "a", "at": [0.1, 0.1], "every": 0}], {}, "probes.0.every"),
    # adaptive h (in a scene without boundary particles, which adaptive h refuses first)
    ([{"name": "a", "at": [0.1, 0.1]}], {"kernel.adaptive": True}, "probes"),
    ([{"name": "a", "quantity": "flux", "at": [0.1, 0.1], "radius": 0.1}], {}, "probes.0.normal"),
    ([{"name": "a", "quantity": "flux", "at": [0.1, 0.1], "normal": [0.0, 0.0], "radius": 0.1}], {},
     "probes.0.normal"),
    ([{"name": "a", "quantity": "flux", "at": [0.1, 0.1], "normal": [0.0, 1.0]}], {}, "probes.0.radius"),
    ([{"name": "a", "at": [0.1, 0.1], "radius": 0.1}], {}, "probes.0.radius"),
    ([{"name": "a", "quantity": "elevation", "at": [0.1, 0.1]}], {}, "probes.0.span"),
], ids=["at-length", "span-length", "duplicate", "outside", "quantity", "every", "adaptive", "flux-normal",
        "flux-zero-normal", "flux-radius", "radius-not-flux", "elevation-span"])
def test_bad_probes_are_one_line_naming_the_key(tmp_path, probes, over, key):
    data = scene(2, probes=probes, **over) if over else tank(probes=probes)
    path = write_yaml(tmp_path / "bad.yaml", data)
    out = tmp_path / "out"
    p = subprocess.run([*SPHRUN, "run", str(path), "-o", str(out), "-q"], capture_output=True, text=True)
    assert p.returncode == 2
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in p.stderr
    assert f"bad.yaml: {key}: " in lines[0]
    assert not out.exists()


# ------------------------------------------------------------------ the sampler alone
class _FakeSim:
    """The interface the sampler reads: cfg, h, n_fluid and fields in id order."""

    def __init__(self, cfg, x, p, n_fluid=None, rho=1000.0):
        self.cfg = cfg
        self.h = cfg.kernel.hdx * cfg.particles.spacing
        self.n_fluid = x.shape[0] if n_fluid is None else n_fluid
        d = cfg.particles.spacing ** cfg.dimension
        self.f = {"position": x, "pressure": p, "density": np.full(len(x), rho), "mass": np.full(len(x), rho * d),
                  "velocity": np.zeros_like(x)}

    def field(self, name):
        return self.f[name]


def _lattice(n, dx=0.1):
    a = dx * (np.arange(n) + 0.5)
    return np.stack(np.meshgrid(a, a, indexing="ij"), axis=-1).reshape(-1, 2)


def test_sample_points_of_a_sensor():
    cfg = cfg_of(scene(2, probes=[{"name": "p", "at": [0.5, 0.5]},
                                  {"name": "c", "at": [0.5, 0.5], "span": [0.2, 0.0]},
                                  {"name": "s", "at": [0.5, 0.5], "span": [0.2, 0.4], "points": 3}]))
    p, c, s = cfg.probes
    assert np.array_equal(sample_points(p), [[0.5, 0.5]])
    assert np.array_equal(sample_points(c), [[0.5, 0.5]])           # points = 1: the centre
    np.testing.assert_allclose(sample_points(s), [[0.4, 0.3], [0.5, 0.5], [0.6, 0.7]])


def test_shepard_reproduces_constant_and_linear_fields_and_skips_boundary_particles():
    cfg = cfg_of(scene(2, probes=[{"name": "c", "at": [0.5, 0.5]}, {"name": "off", "at": [0.53, 0.47]},
                                  {"name": "dry", "at": [1.8, 1.8]},
                                  {"name": "half", "at": [0.5, 1.0], "span": [0.0, 0.6], "points": 7}]))
    x = _lattice(10)
    lin = 100.0 + 30.0 * x[:, 0] - 20.0 * x[:, 1]
    c, off, dry, half = sample(_FakeSim(cfg, x, lin), cfg.probes)
    assert c == pytest.approx(100.0 + 15.0 - 10.0, rel=1e-13)  # a symmetric full support: exact
    # an off-lattice point: off by |grad p| times the offset of the neighbours' weighted
    # centroid from the point, below 0.01 dx in a full lattice (0.003 dx here)
    assert abs(off - (100.0 + 30.0 * 0.53 - 20.0 * 0.47)) < 0.01 * 0.1 * np.hypot(30.0, 20.0)
    assert np.isnan(dry)
    # a sensor from y = 0.7 to 1.3 across the top of the block: the points more than 2h
    # above the last row are dry, and the mean is over the wet ones
    each = np.array([sample(_FakeSim(cfg, x, lin), [cfg.probes[0].model_copy(update={"at": list(pt)})])[0]
                     for pt in sample_points(cfg.probes[3])])
    assert np.isnan(each[-1]) and np.all(np.isfinite(each[:-1]))
    assert half == pytest.approx(np.mean(each[:-1]), rel=1e-13)
    assert np.all(np.isfinite(sample(_FakeSim(cfg, x, np.full(len(x), 7.0)), cfg.probes[:2])))
    # boundary particles (ids >= n_fluid) with an absurd pressure right at the probe change nothing
    xb = np.vstack([x, [[0.5, 0.5], [0.52, 0.5]]])
    pb = np.concatenate([lin, [1e9, 1e9]])
    assert sample(_FakeSim(cfg, xb, pb, n_fluid=len(x)), cfg.probes[:1])[0] == c


def test_a_wet_threshold_drys_a_point_that_only_a_lone_particle_reaches():
    """A lone particle 1.9 h from a point (kernel sum W V = 0.001): normalised, it
    sets the whole value (its pressure, 5e4), however little of the support it fills;
    with wet = 0.25 the point is dry.  A point at the face of a filled half-plane
    (kernel sum about 1/2) reads the same with and without the threshold, and a
    threshold above its sum drys it too."""
    probes = [{"name": "any", "at": [1.5, 0.5]}, {"name": "wet", "at": [1.5, 0.5], "wet": 0.25},
              {"name": "face", "at": [1.0, 0.5]}, {"name": "face_wet", "at": [1.0, 0.5], "wet": 0.25},
              {"name": "face_dry", "at": [1.0, 0.5], "wet": 0.6}]
    cfg = cfg_of(scene(2, probes=probes))
    h = cfg.kernel.hdx * cfg.particles.spacing
    x = np.vstack([_lattice(10), [[1.5 + 1.9 * h, 0.5]]])  # the block fills [0, 1]^2
    p = np.concatenate([np.full(100, 7.0), [5e4]])
    lone, wet, face, face_wet, face_dry = sample(_FakeSim(cfg, x, p), cfg.probes)
    vol = cfg.particles.spacing ** 2
    gamma = lambda pt: float(np.sum(kernel_w(np.hypot(*(x - pt).T), h, 2, CUBIC_SPLINE)) * vol)  # noqa: E731
    assert gamma([1.5, 0.5]) < 0.01 and 0.4 < gamma([1.0, 0.5]) < 0.6
    assert lone == pytest.approx(5e4, rel=1e-12) and np.isnan(wet)
    assert face == pytest.approx(7.0, rel=1e-13)
    assert face_wet == face and np.isnan(face_dry)


def test_wet_applies_to_value_probes_only():
    with pytest.raises(sphrun.errors.ConfigError, match="probes.0.wet"):
        cfg_of(scene(2, probes=[{"name": "e", "quantity": "elevation", "at": [0.5, 0.2], "span": [0.0, 0.4],
                                 "points": 5, "wet": 0.5}]))


def test_shepard_wraps_periodic_axes():
    """cos(2 pi x) on a periodic lattice: read at the seam x = 0 it is the negative of
    its reading at x = 0.5 (the same neighbourhood, mirrored), which needs the
    particles on the other side of the seam."""
    data = scene(2, physics__density="summation",
                 probes=[{"name": "seam", "at": [0.0, 0.45]}, {"name": "mid", "at": [0.5, 0.45]}])
    data["domain"] = {"lo": [0.0, 0.0], "hi": [1.0, 1.0], "periodic": [True, True]}
    data["particles"]["blocks"][0].update({"lo": [0.0, 0.0], "hi": [1.0, 1.0]})
    data["particles"]["spacing"] = 0.05
    cfg = cfg_of(data)
    x = _lattice(20, 0.05)
    seam, mid = sample(_FakeSim(cfg, x, np.cos(2 * np.pi * x[:, 0])))
    assert seam > 0.9 and seam == pytest.approx(-mid, rel=1e-12)


def test_schedule_follows_from_the_time_alone():
    spec = SimpleNamespace(every=0.1)
    s = Schedule([spec], 0.0)
    assert s.next_time() == pytest.approx(0.1)
    assert s.due(0.05) == [] and s.due(0.1 * (1 - 1e-13)) == [0]
    assert s.next_time() == pytest.approx(0.2)
    assert s.due(0.35) == [0]                       # 0.2 and 0.3 both passed: one sample
    assert s.next_time() == pytest.approx(0.4)
    assert Schedule([spec], 0.35).next_time() == pytest.approx(0.4)  # a resume at t = 0.35
    assert Schedule([], 0.0).next_time() == np.inf and Schedule([], 0.0).due(1.0) == []


def test_sampler_on_a_float32_like_state_uses_float64():
    cfg = cfg_of(scene(2, probes=[{"name": "c", "at": [0.5, 0.5]}]))
    x = _lattice(10).astype(np.float32)
    v = ProbeSampler(cfg)(_FakeSim(cfg, x, np.full(len(x), 3.0, np.float32)))[0]
    assert v.dtype == np.float64 and v == pytest.approx(3.0, rel=1e-12)


# ------------------------------------------------------------------ gauges: flux and elevation
@pytest.fixture(scope="module")
def gauges(tmp_path_factory):
    """(a) a uniform flow u = (0.5, 0) filling a periodic box, flux sections across
    it straight and at 45 degrees; (b) a block falling freely through a horizontal
    section wide enough for all of it, and a line gauge through its top."""
    root = tmp_path_factory.mktemp("gauges")
    a = scene(2, domain={"lo": [0.0, 0.0], "hi": [1.0, 1.0], "periodic": [True, True]}, particles__spacing=0.05,
              physics={"artificial_viscosity": None}, time__end=0.02, output__frames=2,
              probes=[{"name": "q", "quantity": "flux", "at": [0.5, 0.5], "normal": [1.0, 0.0], "radius": 0.3,
                       "every": 0.005},
                      {"name": "q45", "quantity": "flux", "at": [0.5, 0.5], "normal": [1.0, 1.0], "radius": 0.3,
                       "every": 0.005}])
    a["particles"]["blocks"][0]["velocity"] = [0.5, 0.0]
    b = scene(2, domain={"lo": [-1.0, -3.0], "hi": [2.0, 2.0]}, particles__spacing=0.05,
              physics={"gravity": [0.0, -9.81]}, particles__blocks__0__hi=[1.0, 0.5], time__end=0.45,
              output__frames=3,
              probes=[{"name": "q", "quantity": "flux", "at": [0.5, -0.2], "normal": [0.0, -1.0], "radius": 1.0,
                       "every": 0.002},
                      {"name": "level", "quantity": "elevation", "at": [0.5, 0.5], "span": [0.0, 1.0],
                       "points": 101, "every": 0.05}])
    for name, data in (("a", a), ("b", b)):
        assert sphrun.run(cfg_of(data), root / name).status == "completed"
    return sphrun.load(root / "a"), sphrun.load(root / "b")


def test_flux_of_a_uniform_flow_is_rho_u_times_the_section(gauges):
    """rho u.n 2R exactly in the continuum; the lattice's quadrature of the kernel
    sum (sum_f V_f W = 1 + O(1e-4) at hdx 1.3 on a square lattice) is the error."""
    tr, _ = gauges
    _, q = tr.probes["q"]
    _, q45 = tr.probes["q45"]
    assert np.allclose(q, 1000.0 * 0.5 * 0.6, rtol=1e-3)
    assert np.allclose(q45, 1000.0 * 0.5 * 0.6 / np.sqrt(2.0), rtol=1e-3)
    with h5py.File(tr.path, "r") as f:
        assert f["probes/q/value"].attrs["unit"] == "kg s-1 m-1"  # 2D: per unit depth


def test_mass_through_a_section_is_the_time_integral_of_the_flux(gauges):
    """All of a freely falling block passes the section by the end: the integral of
    Q dt is the block's mass (per unit depth), to the trapezoid rule over samples
    every 2 ms of a pulse 0.15 s long (1e-3)."""
    _, tr = gauges
    t, q = tr.probes["q"]
    assert np.all(tr.position[-1][:, 1] < -0.2 - 2 * 1.3 * 0.05)  # every particle beyond its support
    assert q[0] == 0.0 and q[-1] == 0.0 and np.all(q >= 0.0)
    assert np.trapezoid(q, t) == pytest.approx(tr.mass.sum(), rel=1e-3)


def test_elevation_gauge_finds_the_falling_surface(gauges):
    """The block's top surface (top row + dx/2, falling as 0.5 - g t^2 / 2 while it
    is in the span) within a quarter of the spacing; dry once it has left the span."""
    _, tr = gauges
    t, level = tr.probes["level"]
    top = tr.position[0][:, 1].max() + 0.025 - 0.5 * 9.81 * t ** 2
    inside = top > 0.0 + 0.05  # the span runs from y = 0 to 1
    assert inside.sum() >= 6 and np.all(np.abs(level[inside] - top[inside]) < 0.05 / 4), (level, top)
    assert np.sum(top < -0.2) >= 2 and np.all(np.isnan(level[top < -0.2]))


def test_section_points_cover_the_section():
    from sphrun.probes import section_points

    p, w = section_points(np.array([0.5, 0.5]), np.array([0.0, 2.0]), 0.3, 0.025)
    assert p.shape == (24, 2) and np.allclose(p[:, 1], 0.5) and w.sum() == pytest.approx(0.6)
    assert np.allclose(p[:, 0].min(), 0.2 + 0.0125) and np.allclose(p[:, 0].max(), 0.8 - 0.0125)
    p, w = section_points(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.1, 0.01)
    assert np.allclose(p[:, 2], 0.0) and np.all(np.hypot(p[:, 0], p[:, 1]) <= 0.1 + 1e-12)
    assert w.sum() == pytest.approx(np.pi * 0.01) and p.shape[0] > 250


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("shape", ["point", "line", "cloud"])
def test_tiled_kernel_weights_are_those_of_every_pair(dim, shape):
    """A probe evaluates W tile by tile, only for the particles near each tile
    (ProbeSampler._weights): the weights, zeros beyond the support included, are
    those of the whole (point, particle) table to the bit, for a single point, a
    line of points and a cloud much wider than the support."""
    from sphrun.kernels import KERNELS, SUPPORT
    from sphrun.probes import _tiles

    rng = np.random.default_rng(7 + dim)
    h = 0.05
    if shape == "point":
        off = np.zeros((1, dim))
    elif shape == "line":
        off = np.zeros((40, dim))
        off[:, -1] = np.linspace(-0.3, 0.3, 40)
    else:
        off = rng.uniform(-0.4, 0.4, (300, dim))
    rel = rng.uniform(-0.6, 0.6, (2000, dim))
    for kind in KERNELS.values():
        sampler = SimpleNamespace(_offsets=[off], _tiles=[_tiles(off, SUPPORT * h)], h=h, dim=dim, kind=kind)
        got = ProbeSampler._weights(sampler, 0, rel)
        dx = (off[:, None, :] - rel[None, :, :]).reshape(-1, dim)
        want = kernel_w(np.sqrt(np.einsum("md,md->m", dx, dx)), h, dim, kind).reshape(off.shape[0], -1)
        assert np.array_equal(got, want) and np.count_nonzero(want) > 0
        assert sum(len(p) for p, _, _ in sampler._tiles[0]) == off.shape[0]   # every point in one tile
