"""The XDMF sidecar opened by the readers people use: VTK's vtkXdmfReader,
meshio, pyvista and (where installed) ParaView's default reader, in 1D, 2D with
boundary particles, 3D, and a periodic box; each finds every frame's points,
one 3-vector velocity, every scalar field and the species array."""

import numpy as np
import pytest

import sphrun

from conftest import cfg_of, scene
from readers import check_frames, paraview_available, read_meshio, read_paraview, read_pyvista, read_vtk


def _wall_scene():
    """2D: a fluid block resting on a floor of boundary particles (ids after the fluid's)."""
    data = scene(2, particles__spacing=0.1, physics={"gravity": [0.0, -9.81]}, time__end=0.01, output__frames=2)
    data["particles"]["blocks"].append({"kind": "lattice", "lo": [-0.3, -0.3], "hi": [1.0, -0.05],
                                        "boundary": True})
    return data


SCENES = {
    "1d": lambda: scene(1, particles__spacing=0.05, particles__blocks__0__perturb={"pressure": 0.02},
                        time__end=0.01, output__frames=2),
    "2d_walls": _wall_scene,
    "3d": lambda: scene(3, particles__spacing=0.2, particles__blocks__0__perturb={"pressure": 0.02},
                        time__end=0.01, output__frames=2),
    "2d_periodic": lambda: scene(2, domain={"lo": [0.0, 0.0], "hi": [1.0, 1.0], "periodic": [True, True]},
                                 particles__spacing=0.1, particles__blocks__0__perturb={"pressure": 0.02},
                                 time__end=0.01, output__frames=2),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("readers")
    out = {}
    for name, make in SCENES.items():
        res = sphrun.run(cfg_of(make()), root / name)
        assert res.status == "completed", res.reason
        out[name] = sphrun.load(root / name)
    return out


@pytest.mark.parametrize("name", list(SCENES))
@pytest.mark.parametrize("reader", [read_vtk, read_meshio, read_pyvista], ids=["vtk", "meshio", "pyvista"])
def test_reader_finds_every_frame_and_field(runs, name, reader):
    tr = runs[name]
    frames = reader(tr.path.with_suffix(".xdmf"))
    # meshio reads the points of the first frame only (its time series share one mesh)
    check_frames(frames, tr, moving_points=reader is not read_meshio)
    assert np.any(tr.position[-1] != tr.position[0])  # so moving points are tested


def test_boundary_particles_carry_their_species(runs):
    tr = runs["2d_walls"]
    assert 0 < tr.fluid < tr.n
    species = read_vtk(tr.path.with_suffix(".xdmf"))[0][2]["species"]
    assert species[: tr.fluid].max() == 0 and species[tr.fluid:].min() == 1


@pytest.mark.skipif(not paraview_available(), reason="ParaView (pvpython) is not installed: apt install paraview")
def test_paraview_default_reader_opens_every_run(runs):
    """ParaView's own choice of reader for .xdmf (Xdmf3ReaderS in 5.11): it segfaulted
    on hyperslab items in 2D and read 0 points in 1D and 3D."""
    got = read_paraview([tr.path.with_suffix(".xdmf") for tr in runs.values()])
    for tr in runs.values():
        frames = got[tr.path.with_suffix(".xdmf")]
        assert frames[0][3].startswith("Xdmf3Reader")
        check_frames([f[:3] for f in frames], tr)
