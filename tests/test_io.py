"""Trajectory files: H5MD 1.1 structure, XDMF read by VTK, round trips, partial files."""

import h5py
import numpy as np
import pytest

import sphrun
from sphrun.config import parse_config

from conftest import cfg_of, scene


@pytest.fixture(scope="module")
def run2d(tmp_path_factory):
    out = tmp_path_factory.mktemp("io") / "run2d"
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.02}, physics={"gravity": [0, -9.81]},
                 time__end=0.02, output__frames=4)
    cfg = cfg_of(data)
    res = sphrun.run(cfg, out)
    return cfg, res, out


def test_h5md_layout(run2d):
    cfg, res, out = run2d
    assert res.status == "completed" and res.exit_code == 0
    with h5py.File(out / "trajectory.h5", "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "sphrun"
        assert f["h5md/creator"].attrs["version"] == sphrun.__version__
        fl = f["particles/fluid"]
        n = res.particles
        nf = 5  # initial + 4 frames
        assert fl["position/value"].shape == (nf, n, 2)
        assert fl["position/step"].shape == (nf,) and fl["position/time"].shape == (nf,)
        for name in ("velocity", "density", "pressure"):
            assert fl[name]["value"].shape[:2] == (nf, n)
            # hard links: one step/time dataset shared by every field of the frame
            assert fl[name]["step"].id == fl["position/step"].id
            assert fl[name]["time"].id == fl["position/time"].id
        box = fl["box"]
        assert int(box.attrs["dimension"]) == 2
        assert [b.decode() if isinstance(b, bytes) else b for b in box.attrs["boundary"]] == ["none", "none"]
        assert box["edges/step"].id == fl["position/step"].id
        assert np.allclose(box["edges/value"][0], [3.0, 3.0])
        assert fl["mass"].shape == (n,)
        assert np.all(np.diff(fl["position/time"][...]) > 0)
        assert fl["position/time"][-1] == pytest.approx(cfg.time.end)
        steps = res.steps
        for name in ("kinetic_energy", "dt", "cfl", "dt_limit", "thermal_energy", "potential_energy"):
            assert f["observables"][name]["value"].shape == (steps + 1,)
        assert f["observables/momentum/value"].shape == (steps + 1, 2)
        assert np.array_equal(f["observables/kinetic_energy/step"][...], np.arange(steps + 1))
        pa = f["parameters"]
        assert pa.attrs["status"] == "completed"
        for key in ("sphrun_version", "numpy_version", "numba_version", "h5py_version", "seed", "host",
                    "command_line", "git_commit"):
            assert key in pa.attrs


def test_config_round_trip_rebuilds_the_run(run2d):
    """The resolved config stored in the file parses back to the same scene."""
    cfg, res, out = run2d
    import yaml

    tr = sphrun.load(out)
    again = parse_config(yaml.safe_load(tr.config))
    assert again == cfg
    assert (out / "config.yaml").read_text() == tr.config


def test_load_matches_the_summary_and_physics(run2d):
    cfg, res, out = run2d
    tr = sphrun.load(out)
    assert tr.status == "completed"
    assert tr.position.shape[0] == len(tr.time) == 5
    # particles are stored in id order: the initial frame is the lattice in order
    x0 = tr.position[0]
    assert np.all(np.diff(x0[:, 1][:10]) > 0)
    ke = 0.5 * np.sum(tr.mass[:, None] * tr.velocity[-1] ** 2)
    assert ke == pytest.approx(tr.observables["kinetic_energy"][-1], rel=1e-12)
    assert tr.observables["time"][-1] == pytest.approx(res.time)
    assert tr.summary["steps"] == res.steps


def _vtk_read(xmf):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXdmfReader()
    r.SetFileName(str(xmf))
    r.UpdateInformation()
    key = vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    info = r.GetOutputInformation(0)
    times = [info.Get(key)[k] for k in range(info.Length(key))]
    frames = []
    for t in times:
        r.UpdateTimeStep(t)
        o = r.GetOutputDataObject(0)
        pd = o.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
        frames.append((vtk_to_numpy(o.GetPoints().GetData()).copy(), {k: v.copy() for k, v in arrays.items()}))
    return times, frames


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_xdmf_is_read_by_vtk(tmp_path, dim):
    data = scene(dim, particles__spacing=0.2 if dim == 3 else 0.1,
                 particles__blocks__0__perturb={"pressure": 0.02}, time__end=0.01, output__frames=2)
    out = tmp_path / "r"
    sphrun.run(cfg_of(data), out)
    tr = sphrun.load(out)
    times, frames = _vtk_read(out / "trajectory.xmf")
    assert np.allclose(times, tr.time)
    for k, (pts, arrays) in enumerate(frames):
        assert pts.shape == (tr.n, 3)
        assert np.array_equal(pts[:, :dim], tr.position[k])
        assert np.all(pts[:, dim:] == 0)
        assert np.array_equal(arrays["density"], tr.density[k])
        assert np.array_equal(arrays["pressure"], tr.pressure[k])
        if dim == 3:
            assert np.array_equal(arrays["velocity"], tr.velocity[k])
        else:
            assert np.array_equal(arrays["velocity_x"], tr.velocity[k][:, 0])


def test_unstable_run_keeps_a_readable_partial_file(tmp_path):
    """A far too large fixed dt: the run stops as unstable, says why and when,
    and the file still holds the frames written before, plus the last good state."""
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.05}, time={"end": 1.0, "dt": 0.05},
                 output__frames=100, physics={"artificial_viscosity": None})
    res = sphrun.run(cfg_of(data), tmp_path / "u")
    assert res.status == "unstable" and res.exit_code == 3
    tr = sphrun.load(tmp_path / "u")
    assert tr.status == "unstable"
    assert tr.status_step == res.failed_step > 0
    assert tr.status_reason and ("CFL" in tr.status_reason or "non-finite" in tr.status_reason
                                 or "domain" in tr.status_reason or "density" in tr.status_reason)
    assert len(tr.time) >= 1
    assert np.all(np.isfinite(tr.position))
    assert tr.observables["step"][-1] == res.steps


def test_a_crash_marks_the_file_failed(tmp_path):
    data = scene(2, time__end=0.05, output__frames=5)

    def boom(p):
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        sphrun.run(cfg_of(data), tmp_path / "c", on_progress=boom)
    tr = sphrun.load(tmp_path / "c")
    assert tr.status == "failed" and "disk on fire" in tr.status_reason
    assert len(tr.time) >= 1
