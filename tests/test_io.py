"""Trajectory files: H5MD 1.1 structure, XDMF read by VTK, round trips, partial files."""

import h5py
import numpy as np
import pytest

import sphrun
from sphrun import checkpoint
from sphrun import h5layout as H
from sphrun import layout as L
from sphrun.config import parse_config
from sphrun.xdmf import xdmf_text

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
        # H5MD's strings are fixed-length (h5py returns bytes for those, str for variable-length)
        assert f["h5md/creator"].attrs["name"] == b"sphrun"
        assert f["h5md/creator"].attrs["version"] == sphrun.__version__.encode()
        assert list(f["h5md/modules/units"].attrs["version"]) == [1, 0]
        assert f["h5md/modules/units"].attrs["system"] == b"SI"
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
        assert box.attrs["boundary"].tolist() == [b"none", b"none"]
        assert box["edges/step"].id == fl["position/step"].id
        assert np.allclose(box["edges/value"][0], [3.0, 3.0])
        assert fl["mass"].shape == (n,) and fl["mass"].attrs["unit"] == b"kg"
        assert fl["species"][...].tolist() == [0] * n  # no boundary particles here
        # units on every time and every value, as H5MD's units module asks
        assert fl["position/time"].attrs["unit"] == b"s" and box["edges/value"].attrs["unit"] == b"m"
        assert fl["velocity/value"].attrs["unit"] == b"m s-1" and fl["pressure/value"].attrs["unit"] == b"Pa"
        for name, g in f["observables"].items():
            assert g["time"].attrs["unit"] == b"s" and g["value"].attrs["unit"] == H.OBS_UNITS[name].encode()
        assert f["observables/kinetic_energy/value"].attrs["unit"] == b"J"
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
    from sphrun.runner import CONFIG_HEADER

    assert (out / "config.yaml").read_text() == CONFIG_HEADER + tr.config  # the header marks it sphrun's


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


def test_the_summary_is_the_observables_written(tmp_path):
    """The summary's totals (kept as running totals, not as a list of every step)
    equal what the file's per-step observables give, in a run and in a resumed run."""
    from sphrun.runner import resume
    from sphrun.verdict import energy_drift

    data = scene(2, particles__blocks__0__perturb={"velocity": 0.3}, physics={"gravity": [0.0, -9.81]},
                 time__end=0.05, output__frames=5)
    for stop in (None, 7):
        out = tmp_path / f"run{stop}"
        res = sphrun.run(cfg_of(data), out, max_steps=stop)
        if stop:
            res = resume(out)
        ob = sphrun.load(out).observables
        drift, de = energy_drift(ob["kinetic_energy"], ob["thermal_energy"], ob["potential_energy"])
        assert res.energy_drift == pytest.approx(drift, rel=1e-12, abs=1e-300) and de == pytest.approx(
            res.energy_change, rel=1e-12, abs=1e-300)
        assert res.mean_neighbours == pytest.approx(np.mean(ob["mean_neighbours"]), rel=1e-12)
        assert res.max_density_deviation == np.max(ob["max_density_deviation"])
        names = L.LIMIT_NAMES
        counts = np.bincount(ob["dt_limit"][1:].astype(int), minlength=len(names))
        assert res.limit_counts == {names[k]: int(c) for k, c in enumerate(counts) if c}
        assert res.momentum_drift == pytest.approx(np.linalg.norm(ob["momentum"][-1] - ob["momentum"][0]),
                                                   rel=1e-12, abs=1e-300)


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


def test_every_path_of_the_file_is_one_the_layout_names(run2d):
    """Groups and datasets of a written file, against the names in sphrun.h5layout."""
    cfg, res, out = run2d
    named = {H.H5MD, H.AUTHOR, H.CREATOR, "h5md/modules", H.UNITS_MODULE, "particles", H.FLUID, H.BOX, H.EDGES,
             H.MASS, H.SPECIES, H.OBSERVABLES, H.PARAMETERS, H.CONFIG, H.TERMS, H.SUMMARY, H.CHECKPOINT,
             H.checkpoint_slot(0), H.checkpoint_slot(1), H.XDMF, H.XDMF_VERTICES}
    series = {H.STEP, H.TIME, H.VALUE}
    with h5py.File(out / "trajectory.h5", "r") as f:
        fields = [n for n in f[H.FLUID] if n not in H.NOT_FIELDS]
        named |= {H.field(n) for n in fields} | {H.observable(n) for n in f[H.OBSERVABLES]}
        names = []
        f.visit(names.append)
        for name in names:
            parent, _, leaf = name.rpartition("/")
            assert (name in named or (parent in named and leaf in series)
                    or parent.startswith(H.CHECKPOINT + "/") or parent.startswith(H.XDMF + "/frame_")
                    or name.startswith(H.XDMF + "/frame_")), name
        assert sorted(fields) == ["density", "position", "pressure", "velocity"]
        assert f[H.field(H.POSITION)][H.VALUE].attrs[H.UNIT] == H.UNITS["position"].encode()
        assert sorted(f[H.XDMF]) == [f"frame_{k}" for k in range(5)] + ["vertices"]
        assert f[H.observable(H.MOMENTUM)][H.VALUE].shape[1] == 2
        assert int(f[H.CHECKPOINT].attrs[H.CHECKPOINT_CURRENT]) in (0, 1)
        assert f[H.PARAMETERS].attrs[H.STATUS] == "completed"


def test_checkpoint_slots_alternate_and_only_a_committed_one_counts(tmp_path):
    with h5py.File(tmp_path / "c.h5", "w") as f:
        assert not checkpoint.exists(f)
        a = checkpoint.write(f, {"x": np.arange(3.0)}, {"step": 1}, frames=1, observed_steps=5)
        with pytest.raises(KeyError, match="no complete checkpoint"):
            checkpoint.read(f)
        checkpoint.commit(f, a)
        b = checkpoint.write(f, {"x": np.arange(4.0)}, {"step": 2}, frames=2, observed_steps=9)
        assert {a, b} == {0, 1}
        arrays, attrs = checkpoint.read(f)  # b is written but not committed: a is still the checkpoint
        assert arrays["x"].tolist() == [0.0, 1.0, 2.0] and attrs["step"] == 1
        assert checkpoint.extent(f) == (1, 5)
        checkpoint.commit(f, b)
        assert checkpoint.extent(f) == (2, 9) and checkpoint.read(f)[0]["x"].tolist() == [0.0, 1.0, 2.0, 3.0]
        assert checkpoint.write(f, {"x": np.ones(4)}, {"step": 3}, frames=3, observed_steps=12) == a
        assert checkpoint.read(f)[1]["step"] == 2


def test_xdmf_names_whole_datasets_the_virtual_frames_map():
    """The sidecar reads no hyperslabs (ParaView 5.11's default reader crashes on
    them): geometry, vector velocity and scalars name each frame's virtual
    dataset; topology and species are shared by all frames."""
    text = xdmf_text("t&1.h5", 3, np.array([0.0, 0.5]), ["position", "velocity", "density"])
    lines = text.splitlines()
    assert lines[:4] == ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "<Domain>",
                         '<Grid Name="sphrun" GridType="Collection" CollectionType="Temporal">']
    assert lines.count('<Time Value="0.5"/>') == 1 and text.count('<Grid Name="frame_') == 2
    assert ('<Geometry GeometryType="XYZ"><DataItem Dimensions="3 3" NumberType="Float" Precision="8" '
            'Format="HDF">t&amp;1.h5:/xdmf/frame_1/position</DataItem></Geometry>') in lines
    assert text.count('<Attribute Name="velocity" AttributeType="Vector"') == 2 and "HyperSlab" not in text
    assert text.count("t&amp;1.h5:/xdmf/frame_0/density") == 1
    assert text.count('NumberOfElements="3" NodesPerElement="1"><DataItem Dimensions="3" NumberType="Int" '
                      'Precision="8" Format="HDF">t&amp;1.h5:/xdmf/vertices</DataItem></Topology>') == 2
    assert text.count("t&amp;1.h5:/particles/fluid/species") == 2
    assert text.endswith("</Grid>\n</Domain>\n</Xdmf>\n")


def test_an_independent_h5md_reader_reads_the_file(run2d):
    """pyh5md (the H5MD project's Python module) finds the particle group, the
    time elements with their step and time, the fixed species element, the box
    and the observables, and the values are the run's."""
    pyh5md = pytest.importorskip("pyh5md")
    cfg, res, out = run2d
    tr = sphrun.load(out)
    with pyh5md.File(str(out / "trajectory.h5"), "r") as f:
        g = f.particles_group("fluid")
        pos = pyh5md.element(g, "position")
        assert pos.element_type == "TimeElement"
        assert np.array_equal(pos.value[...], tr.position) and np.array_equal(pos.time[...], tr.time)
        assert pos.value.attrs["unit"] == b"m" and pos.time.attrs["unit"] == b"s"
        vel = pyh5md.element(g, "velocity")
        assert np.array_equal(vel.step[...], pos.step[...]) and np.array_equal(vel.value[...], tr.velocity)
        species = pyh5md.element(g, "species")
        assert species.element_type == "FixedElement" and np.array_equal(species[...], np.zeros(tr.n, np.int32))
        assert int(g["box"].attrs["dimension"]) == 2
        edges = pyh5md.element(g["box"], "edges")
        assert np.allclose(edges.value[0], np.asarray(cfg.domain.hi) - np.asarray(cfg.domain.lo))
        ek = pyh5md.element(f["observables"], "kinetic_energy")
        assert np.array_equal(ek.value[...], tr.observables["kinetic_energy"]) and ek.value.attrs["unit"] == b"J"


def test_load_reads_frames_on_demand_as_numpy_indexes_them(run2d, tmp_path):
    """sphrun.load's fields are read from the file when indexed: any frame, from
    the end, a slice, a frame's particle and a mask give what numpy gives on the
    whole array (a list of frames, particles by stride); out of range is
    IndexError; a frame changed on disk after load is read as it is now (nothing was held in memory); a file cut short after load is
    one DamagedTrajectory line when a frame is read."""
    import shutil

    from sphrun.integrity import DamagedTrajectory
    from sphrun.io import Frames

    _, _, out = run2d
    run = tmp_path / "run"
    shutil.copytree(out, run)
    tr = sphrun.load(run)
    with h5py.File(run / "trajectory.h5", "r") as f:
        whole = {name: f[f"particles/fluid/{name}/value"][...] for name in tr.fields}
    for name, frames in tr.fields.items():
        assert isinstance(frames, Frames) and frames.shape == whole[name].shape and len(frames) == len(tr.time)
        assert np.array_equal(np.asarray(frames), whole[name])
        for key in (0, 2, -1, -len(frames), slice(1, 3), slice(None, None, 2), slice(-2, None), slice(3, 1),
                    (-1, 5), (slice(None), 0), np.array([True, False, True, False, True]), [4, 0],
                    (1, slice(None, None, 3)), ([3, 1], slice(2, None, 4)), (slice(0, 4, 2), slice(5, 1)),
                    (2, -1), (np.array([2, -1]), slice(-5, None))):
            assert np.array_equal(frames[key], whole[name][key]), (name, key)
        for bad in (len(frames), -len(frames) - 1):
            with pytest.raises(IndexError):
                frames[bad]
    assert np.array_equal(tr.position[:, 0, 1], whole["position"][:, 0, 1])
    with h5py.File(run / "trajectory.h5", "r+") as f:
        f["particles/fluid/density/value"][1] = 7.0
    assert np.all(tr.density[1] == 7.0) and np.array_equal(tr.density[2], whole["density"][2])
    data = (run / "trajectory.h5").read_bytes()
    (run / "trajectory.h5").write_bytes(data[: len(data) // 3])
    with pytest.raises(DamagedTrajectory, match=r"trajectory\.h5: cannot read: the file is damaged"):
        tr.position[-1]
