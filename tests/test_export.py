"""sphrun export: VTU + PVD, VTKHDF and CSV hold the trajectory's frames exactly,
open in meshio / pyvista / VTK (and ParaView where installed), and the scene's
walls come as polydata beside them."""

import csv
import subprocess
import sys

import numpy as np
import pytest

import sphrun
from sphrun.export import export

from conftest import cfg_of, funnel_scene
from readers import paraview_available, vtk_times


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """2D: gravity, a funnel wall (two segments) and a floor of boundary particles."""
    out = tmp_path_factory.mktemp("export") / "r"
    assert sphrun.run(cfg_of(funnel_scene()), out).status == "completed"
    return sphrun.load(out)


def _padded(a):
    return np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]))])


def test_vtu_frames_and_pvd_collection(run, tmp_path):
    meshio = pytest.importorskip("meshio")
    pv = pytest.importorskip("pyvista")
    files = export(run.path.parent, "vtu", tmp_path)
    assert files[0].name == "frames.pvd" and (tmp_path / "walls.vtp") in files
    species = (np.arange(run.n) >= run.fluid).astype(np.int32)
    for k in range(len(run.time)):
        m = meshio.read(tmp_path / f"frame_{k:04d}.vtu")
        assert m.cells[0].type == "vertex" and len(m.cells[0].data) == run.n
        assert np.array_equal(m.points, _padded(run.position[k]))
        assert np.array_equal(m.point_data["velocity"], _padded(run.velocity[k]))
        assert np.array_equal(m.point_data["pressure"].reshape(-1), run.pressure[k])  # meshio: [N][1]
        assert np.array_equal(m.point_data["species"].reshape(-1), species)
    r = pv.get_reader(str(files[0]))
    assert np.allclose(r.time_values, run.time, rtol=1e-15)
    r.set_active_time_value(r.time_values[-1])
    assert np.array_equal(r.read()[0].points, _padded(run.position[-1]))


def test_vtkhdf_holds_every_step(run, tmp_path):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    (path, walls) = export(run.path, "vtkhdf", tmp_path)
    r = vtk.vtkHDFReader()
    times = vtk_times(r, path)
    assert np.allclose(times, run.time, rtol=1e-15)
    for k, t in enumerate(times):
        r.UpdateTimeStep(t)
        o = r.GetOutputDataObject(0)
        pd = o.GetPointData()
        assert o.GetNumberOfCells() == run.n
        assert np.array_equal(vtk_to_numpy(o.GetPoints().GetData()), _padded(run.position[k]))
        assert np.array_equal(vtk_to_numpy(pd.GetArray("density")), run.density[k])
        assert np.array_equal(vtk_to_numpy(pd.GetArray("velocity")), _padded(run.velocity[k]))
        assert vtk_to_numpy(pd.GetArray("species")).sum() == run.n - run.fluid


def test_csv_frames_round_trip(run, tmp_path):
    export(run.path, "csv", tmp_path)
    for k in range(len(run.time)):
        with open(tmp_path / f"frame_{k:04d}.csv") as f:
            rows = list(csv.reader(f))
        assert rows[0] == ["id", "species", "t", "x", "y", "vx", "vy", "density", "pressure"]
        a = np.array(rows[1:], dtype=float)
        assert a.shape == (run.n, 9)
        assert np.array_equal(a[:, 0], np.arange(run.n)) and a[:, 1].sum() == run.n - run.fluid
        assert np.all(a[:, 2] == run.time[k])
        assert np.array_equal(a[:, 3:5], run.position[k]) and np.array_equal(a[:, 5:7], run.velocity[k])
        assert np.array_equal(a[:, 7], run.density[k]) and np.array_equal(a[:, 8], run.pressure[k])


def test_walls_polydata_are_the_funnel(run, tmp_path):
    pv = pytest.importorskip("pyvista")
    export(run.path, "csv", tmp_path)
    w = pv.read(str(tmp_path / "walls.vtp"))
    assert w.n_cells == 2 and w.n_lines == 2  # the funnel's two slanted walls in 2D
    z = np.sort(np.unique(np.round(w.points[:, 1], 12)))
    assert z.tolist() == [1.3, 1.8] and np.all(w.points[:, 2] == 0)
    assert sorted(np.round(w.points[:, 0], 12).tolist()) == [-0.1, 0.3, 0.7, 1.1]


def test_export_errors_are_one_line(run, tmp_path):
    cmd = [sys.executable, "-m", "sphrun.cli", "export"]
    p = subprocess.run(cmd + [str(run.path.parent), "--format", "stl"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--format stl: unknown format (valid: vtu, vtkhdf, csv)" in p.stderr
    assert "Traceback" not in p.stderr
    p = subprocess.run(cmd + [str(tmp_path / "nothing")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "no trajectory.h5 here" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.skipif(not paraview_available(), reason="ParaView (pvpython) is not installed: apt install paraview")
def test_paraview_opens_the_pvd_and_the_walls(run, tmp_path):
    export(run.path, "vtu", tmp_path)
    script = ("import sys\nfrom paraview.simple import OpenDataFile\nfrom paraview import servermanager\n"
              "for p in sys.argv[1:]:\n    r = OpenDataFile(p); r.UpdatePipelineInformation()\n"
              "    ts = r.TimestepValues; ts = (list(ts) if hasattr(ts, '__len__') else [ts]) or [0.0]\n"
              "    r.UpdatePipeline(ts[-1])\n"
              "    print('OUT', len(ts), servermanager.Fetch(r).GetNumberOfPoints())\n")
    p = subprocess.run(["pvpython", "-c", script, str(tmp_path / "frames.pvd"), str(tmp_path / "walls.vtp")],
                       capture_output=True, text=True, timeout=300)
    got = [line.split()[1:] for line in p.stdout.splitlines() if line.startswith("OUT")]
    assert got == [[str(len(run.time)), str(run.n)], ["1", "4"]], p.stderr[-1500:]
