"""Meshes from files (trimesh): fluid filling a closed mesh, triangle walls the
fluid cannot cross, and one-line errors for files that cannot serve."""

import subprocess
import sys

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

import sphrun  # noqa: E402
from sphrun.meshes import load_mesh, winding_number  # noqa: E402
from sphrun.scenes import build_particles, count_particles  # noqa: E402

from conftest import ROOT, cfg_of, write_yaml  # noqa: E402

SPHRUN = [sys.executable, "-m", "sphrun.cli"]


def _scene(blocks, boundaries=(), end=0.01, **extra):
    return {"name": "mesh", "dimension": 3, "domain": {"lo": [0.0, 0.0, 0.0], "hi": [1.0, 1.0, 1.0]},
            "particles": {"spacing": 0.05, "blocks": blocks},
            "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 20.0, "gamma": 7.0}},
            "boundaries": list(boundaries), "time": {"end": end}, "output": {"frames": 2}, **extra}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("meshes")
    trimesh.creation.box(extents=[0.4, 0.4, 0.4]).apply_translation([0.5, 0.5, 0.5]).export(root / "cube.stl")
    trimesh.creation.icosphere(subdivisions=3, radius=0.3).apply_translation([0.5, 0.5, 0.5]).export(
        root / "ball.obj")
    floor = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]])
    floor.export(root / "floor.stl")  # an open sheet, in mesh units of 1 m
    return root


def test_winding_number_is_one_inside_and_zero_outside(files):
    m = load_mesh(str(files / "ball.obj"), 1.0, None, "<t>", "k")
    assert m.closed and m.faces.shape[0] == 1280
    w = winding_number(np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 0.75], [0.5, 0.5, 0.85], [0.0, 0.0, 0.0]]),
                       m.triangles)
    assert np.allclose(w, [1, 1, 0, 0], atol=1e-9)


def test_fill_of_a_cube_is_the_lattice_block(files):
    cfg = cfg_of(_scene([{"kind": "mesh_fill", "file": str(files / "cube.stl")}]))
    lat = cfg_of(_scene([{"kind": "lattice", "lo": [0.3, 0.3, 0.3], "hi": [0.7, 0.7, 0.7]}]))
    a = build_particles(cfg)
    b = build_particles(lat)
    # STL holds float32 vertices: the lattices agree to its precision
    assert a.n == b.n == 8 ** 3 and np.allclose(np.sort(a.x, axis=0), np.sort(b.x, axis=0), atol=1e-6)
    assert count_particles(cfg) == 512


def test_fill_of_a_ball_has_its_volume(files):
    """The lattice points inside a faceted ball of radius 0.3 (dx = 0.05, 6 layers
    across the radius): N dx^3 within 3 % of the mesh's volume, as a lattice sampling
    of a smooth body of that size gives (surface area x dx / 2 / volume = 25 %
    at worst for one layer, averaging out over the surface)."""
    cfg = cfg_of(_scene([{"kind": "mesh_fill", "file": str(files / "ball.obj"), "scale": 1.0}]))
    ps = build_particles(cfg)
    vol = load_mesh(str(files / "ball.obj"), 1.0, None, "<t>", "k").volume
    assert ps.n * 0.05 ** 3 == pytest.approx(vol, rel=0.03)
    assert np.all(np.linalg.norm(ps.x - 0.5, axis=1) < 0.3)


def test_fluid_stays_on_its_side_of_mesh_walls(files):
    """A block falling under gravity onto an open mesh sheet (scaled and raised
    to z = 0.2) and around a closed cube, in a box: no particle below the sheet,
    none inside the cube, at any frame."""
    data = _scene([{"kind": "lattice", "lo": [0.05, 0.05, 0.55], "hi": [0.95, 0.95, 0.75]}],
                  # the sheet reaches under the box's walls: a finite wall ending exactly on a plane
                  # wall leaks at the seam (a crossing point just past its edge is pushed back in by the plane)
                  [{"kind": "mesh", "file": str(files / "floor.stl"), "scale": 1.2, "offset": [-0.1, -0.1, 0.2]},
                   {"kind": "mesh", "file": str(files / "cube.stl"), "scale": 0.5, "offset": [0.25, 0.25, 0.2]},
                   {"kind": "box", "lo": [0.0, 0.0, 0.0], "hi": [1.0, 1.0, 1.0]}],  # the splash stays in
                  end=0.3, physics={"gravity": [0.0, 0.0, -9.81]})
    data["output"]["frames"] = 6
    res = sphrun.run(cfg_of(data), files / "run")
    assert res.status == "completed", res.reason
    tr = sphrun.load(files / "run")
    x = tr.position
    assert x[-1][:, 2].min() < 0.26  # the fluid reached the sheet
    on_top = (np.abs(x[-1][:, 0] - 0.5) < 0.08) & (np.abs(x[-1][:, 1] - 0.5) < 0.08)
    assert on_top.any() and x[-1][on_top, 2].min() > 0.55 - 1e-6  # and lies on the cube, not in it
    assert np.all(x[:, :, 2] > 0.2)
    # 0.5 x (0.3..0.7) + offset: x, y in 0.4..0.6, z in 0.35..0.55 (to the STL's float32)
    cube_lo, cube_hi = np.array([0.4, 0.4, 0.35]) + 1e-6, np.array([0.6, 0.6, 0.55]) - 1e-6
    inside = np.all((x > cube_lo) & (x < cube_hi), axis=2)
    assert not inside.any()


@pytest.mark.parametrize("case, key, message", [
    ("missing", "particles.blocks.0.file", "cannot read"),
    ("open", "particles.blocks.0.file", "is not closed (watertight)"),
    ("2d", "particles.blocks.0.kind", "mesh_fill needs dimension 3"),
    ("not-a-mesh", "boundaries.0.file", "junk.stl holds no triangles"),
])
def test_bad_meshes_are_one_line_naming_the_key(files, tmp_path, case, key, message):
    (tmp_path / "junk.stl").write_text("solid junk\n this is not an stl\n")
    block = {"kind": "mesh_fill", "file": "cube.stl"}
    boundaries = []
    data = _scene([block])
    if case == "missing":
        block["file"] = "nowhere.stl"
    elif case == "open":
        block["file"] = str(files / "floor.stl")
    elif case == "2d":
        data.update(dimension=2, domain={"lo": [0.0, 0.0], "hi": [1.0, 1.0]})
    else:
        data["particles"]["blocks"] = [{"kind": "lattice", "lo": [0.1, 0.1, 0.1], "hi": [0.3, 0.3, 0.3]}]
        boundaries = [{"kind": "mesh", "file": "junk.stl"}]
    data["boundaries"] = boundaries
    path = write_yaml(tmp_path / "bad.yaml", data)
    p = subprocess.run([*SPHRUN, "check", str(path)], capture_output=True, text=True, timeout=300)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert f"bad.yaml: {key}: " in lines[0] and message in lines[0]


def test_a_relative_mesh_file_is_found_from_anywhere(files, tmp_path):
    """Relative to the config file, and stored absolute in the resolved config."""
    path = write_yaml(files / "rel.yaml", _scene([{"kind": "mesh_fill", "file": "cube.stl"}]))
    import os

    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # sphrun importable from another folder, installed or not
    p = subprocess.run([*SPHRUN, "run", str(path), "-o", str(tmp_path / "r"), "-q", "--max-steps", "2"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=600, env=env)
    assert p.returncode == 0, p.stderr
    assert f"file: {files / 'cube.stl'}" in (tmp_path / "r" / "config.yaml").read_text()
    assert sphrun.load(tmp_path / "r").n == 512
