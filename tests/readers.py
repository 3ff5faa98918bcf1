"""Open a run's XDMF sidecar with the readers people use, each returning the same
summary per frame: (time, points [N][3], {array name: values}).

- ``vtk``: VTK's vtkXdmfReader (the pip ``vtk`` wheel; ParaView's legacy reader)
- ``meshio``: meshio's XDMF TimeSeriesReader (points and cells from the first grid)
- ``pyvista``: ``pyvista.get_reader`` (what ``pv.read`` picks for ``.xdmf``)
- ``paraview``: ParaView's default reader for the file (Xdmf3ReaderS in 5.11), in a
  ``pvpython`` subprocess: present where Debian's ``paraview`` is installed
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


def vtk_times(reader, path: Path) -> list[float]:
    """Point a VTK reader at ``path`` and return the time steps it offers."""
    import vtk

    reader.SetFileName(str(path))
    reader.UpdateInformation()
    key = vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    info = reader.GetOutputInformation(0)
    return [info.Get(key)[k] for k in range(info.Length(key))]


def read_vtk(path: Path):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXdmfReader()
    times = vtk_times(r, path)
    frames = []
    for t in times:
        r.UpdateTimeStep(t)
        o = r.GetOutputDataObject(0)
        pd = o.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)).copy() for i in range(pd.GetNumberOfArrays())}
        frames.append((t, vtk_to_numpy(o.GetPoints().GetData()).copy(), arrays))
    return frames


def read_meshio(path: Path):
    meshio = pytest.importorskip("meshio")
    frames = []
    with meshio.xdmf.TimeSeriesReader(str(path)) as r:
        points, cells = r.read_points_cells()
        assert [c.type for c in cells] == ["vertex"] and len(cells[0].data) == len(points)
        for k in range(r.num_steps):
            t, point_data, _ = r.read_data(k)
            frames.append((t, points, {name: np.asarray(v) for name, v in point_data.items()}))
    return frames


def read_pyvista(path: Path):
    pv = pytest.importorskip("pyvista")
    assert pv.read(str(path)).n_points > 0  # the one-call route a user tries first
    r = pv.get_reader(str(path))
    frames = []
    for k, t in enumerate(r.time_values):
        r.set_active_time_point(k)
        m = r.read()
        frames.append((t, np.asarray(m.points), {name: np.asarray(m.point_data[name]) for name in m.point_data}))
    return frames


_PV_SCRIPT = r"""
import json, sys
from paraview import servermanager
from paraview.simple import OpenDataFile
from vtk.util.numpy_support import vtk_to_numpy
out = {}
for path in sys.argv[1:]:
    r = OpenDataFile(path)
    r.UpdatePipelineInformation()
    frames = []
    ts = r.TimestepValues  # a list, a float for one time step, empty for none
    for t in (list(ts) if hasattr(ts, "__len__") else [ts]) or [0.0]:
        r.UpdatePipeline(t)
        d = servermanager.Fetch(r)
        pd = d.GetPointData()
        frames.append({"time": t, "reader": r.GetXMLName(),
                       "points": vtk_to_numpy(d.GetPoints().GetData()).tolist() if d.GetPoints() else [],
                       "arrays": {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)).tolist()
                                  for i in range(pd.GetNumberOfArrays())}})
    out[path] = frames
print("JSON" + json.dumps(out))
"""


_PARAVIEW: dict = {}


def paraview_available() -> bool:
    """pvpython is on the PATH and imports paraview.simple (an install that cannot
    run at all is a missing ParaView, not a failing reader)."""
    if "ok" not in _PARAVIEW:
        exe = shutil.which("pvpython")
        ok = False
        if exe:
            try:
                ok = subprocess.run([exe, "-c", "import paraview.simple"], capture_output=True,
                                    timeout=120).returncode == 0
            except (OSError, subprocess.TimeoutExpired):
                ok = False
        _PARAVIEW["ok"] = ok
    return _PARAVIEW["ok"]


def read_paraview(paths: list[Path]):
    """Frames of each file as ParaView's default reader gives them (one pvpython for all)."""
    if not paraview_available():
        pytest.skip("ParaView (pvpython) is not installed: apt install paraview")
    p = subprocess.run(["pvpython", "-c", _PV_SCRIPT, *map(str, paths)], capture_output=True, text=True,
                       timeout=600)
    line = [s for s in p.stdout.splitlines() if s.startswith("JSON")]
    assert p.returncode == 0 and line, f"pvpython failed (exit {p.returncode}): {p.stderr[-2000:]}"
    raw = json.loads(line[0][4:])
    return {Path(k): [(f["time"], np.asarray(f["points"]).reshape(-1, 3), {n: np.asarray(v) for n, v in
                                                                            f["arrays"].items()}, f["reader"])
                      for f in v] for k, v in raw.items()}


def check_frames(frames, tr, *, moving_points: bool = True) -> None:
    """A reader's frames against the trajectory: times, point positions (padded to
    3D with zeros), one 3-vector velocity, the scalar fields and the species."""
    assert len(frames) == len(tr.time)
    species = (np.arange(tr.n) >= tr.fluid).astype(np.int32)
    for k, (t, points, arrays, *_) in enumerate(frames):
        assert t == pytest.approx(tr.time[k], rel=1e-12, abs=1e-300)
        assert points.shape == (tr.n, 3)
        if moving_points or k == 0:
            assert np.array_equal(points[:, :tr.dim], tr.position[k])
            assert np.all(points[:, tr.dim:] == 0)
        v = arrays["velocity"]
        assert v.shape == (tr.n, 3)
        assert np.array_equal(v[:, :tr.dim], tr.velocity[k]) and np.all(v[:, tr.dim:] == 0)
        for name in tr.fields:
            if name not in ("position", "velocity"):
                assert np.array_equal(arrays[name], tr.fields[name][k]), name
        assert np.array_equal(arrays["species"], species)


if __name__ == "__main__":  # python tests/readers.py RUN/trajectory.xdmf: what each reader sees
    for reader in (read_vtk, read_meshio, read_pyvista):
        fr = reader(Path(sys.argv[1]))
        print(reader.__name__, len(fr), "frames", fr[-1][1].shape, sorted(fr[-1][2]))
