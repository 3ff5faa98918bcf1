"""Damaged trajectory files: every way a file can be damaged gives one line naming
the file and what is wrong (exit 2), never a traceback, and a resume never carries
a damaged state on.

A run stopped at its step cap (resumable) is damaged in 42 ways: parts removed,
attributes rewritten, the checkpoint changed, the file cut short, bytes flipped;
then ``info``, ``resume``, ``export`` and ``report`` are called on it through the
CLI.  A hypothesis test flips random bytes anywhere in the file."""

import hashlib
import shutil

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings, strategies as st
from typer.testing import CliRunner

import sphrun
from sphrun.cli import app
from sphrun.integrity import DamagedTrajectory

from conftest import scene, write_yaml

runner = CliRunner()
STEPS = 8  # the step cap of the damaged run: it stops at a frame with its checkpoint


def _scene():
    return scene(2, particles__blocks__0__perturb={"pressure": 0.05}, time__end=0.05, output__frames=5)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(stopped run, the same run resumed to its end undamaged)."""
    root = tmp_path_factory.mktemp("corrupt")
    cfg = write_yaml(root / "s.yaml", _scene())
    stopped = root / "stopped"
    r = runner.invoke(app, ["run", str(cfg), "-o", str(stopped), "-q", "--max-steps", str(STEPS)])
    assert r.exit_code == 0, r.output
    assert sphrun.load(stopped).status == "stopped"
    done = root / "done"
    shutil.copytree(stopped, done)
    r = runner.invoke(app, ["resume", str(done), "-q"])
    assert r.exit_code == 0, r.output
    return stopped, done


# ------------------------------------------------------------------ the damage
def _edit(fn):
    def do(path):
        with h5py.File(path, "r+") as f:
            fn(f)
    return do


def _raw(fn):
    def do(path):
        b = bytearray(path.read_bytes())
        fn(b)
        path.write_bytes(bytes(b))
    return do


def _flip(seed, count, lo=0.0, hi=1.0):
    def fn(b):
        for k in np.random.default_rng(seed).integers(int(lo * len(b)), int(hi * len(b)), count):
            b[k] ^= 0xFF
    return _raw(fn)


def _replace(path, data):
    def fn(f):
        del f[path]
        f[path] = data
    return _edit(fn)


def _slot(f):
    return f"checkpoint/{int(f['checkpoint'].attrs['current'])}"


def _in_slot(fn):
    return _edit(lambda f: fn(f, _slot(f)))


def _reshape(f, s):
    del f[s + "/x"]
    f[s + "/x"] = np.zeros((50, 2))


def _retype(f, s):
    del f[s + "/rho"]
    f[s + "/rho"] = np.zeros(f["particles/fluid/mass"].shape[0], np.int32)


def _bad_bytes(f):
    del f["parameters/config"]
    f.create_dataset("parameters/config", data=np.void(b"\xff\xfe garbage"))


#: name -> (damage, commands that must refuse it with one line)
DAMAGE = {
    "no /parameters": (_edit(lambda f: f.__delitem__("parameters")), {"info", "resume", "export"}),
    "no /observables": (_edit(lambda f: f.__delitem__("observables")), {"info", "resume", "export"}),
    "no config": (_edit(lambda f: f.__delitem__("parameters/config")), {"info", "resume", "export"}),
    "config not text": (_edit(_bad_bytes), {"info", "resume", "export"}),
    "config not UTF-8": (_replace("parameters/config", np.bytes_(b"\xff\xfe garbage")),
                         {"info", "resume", "export"}),
    "config a list": (_replace("parameters/config", "- just\n- a list\n"), {"resume", "export"}),
    "config not a scene": (_replace("parameters/config", "name: x\ndimension: 7\n"), {"resume", "export"}),
    "config an alias bomb": (_replace("parameters/config", "a: &a [1, 1]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefghi", "bcdefghij"))), {"resume", "export"}),
    "status not UTF-8": (_edit(lambda f: f["parameters"].attrs.__setitem__("status", np.bytes_(b"\xff\xfe"))),
                         {"info", "resume", "export"}),
    "no terms": (_edit(lambda f: f.__delitem__("parameters/terms")), {"info", "resume", "export"}),
    "no status": (_edit(lambda f: f["parameters"].attrs.__delitem__("status")), set()),
    "no summary": (_edit(lambda f: f.__delitem__("parameters/summary")), set()),
    "no committed slot": (_edit(lambda f: f["checkpoint"].attrs.__delitem__("current")), {"resume"}),
    "slot 7": (_edit(lambda f: f["checkpoint"].attrs.__setitem__("current", 7)), {"resume"}),
    "slot 'one'": (_edit(lambda f: f["checkpoint"].attrs.__setitem__("current", "one")), {"resume"}),
    "no checkpoint": (_edit(lambda f: f.__delitem__("checkpoint")), {"resume"}),
    "checkpoint x reshaped": (_in_slot(_reshape), {"resume"}),
    "checkpoint x NaN": (_in_slot(lambda f, s: f[s + "/x"].__setitem__((0, 0), np.nan)), {"resume"}),
    "checkpoint x moved 1 mm": (_in_slot(lambda f, s: f[s + "/x"].__setitem__((3, 1), f[s + "/x"][3, 1] + 1e-3)),
                                {"resume"}),
    "checkpoint v removed": (_in_slot(lambda f, s: f.__delitem__(s + "/v")), {"resume"}),
    "checkpoint ids repeated": (_in_slot(lambda f, s: f[s + "/ids"].__setitem__(0, f[s + "/ids"][1])),
                                {"resume"}),
    "checkpoint step removed": (_in_slot(lambda f, s: f[s].attrs.__delitem__("step")), {"resume"}),
    "checkpoint time changed": (_in_slot(lambda f, s: f[s].attrs.__setitem__("time", 0.04)), {"resume"}),
    "checkpoint frames 99": (_in_slot(lambda f, s: f[s].attrs.__setitem__("frames", 99)), {"resume"}),
    "checkpoint rho int": (_in_slot(_retype), {"resume"}),
    "no particles/fluid": (_edit(lambda f: f.__delitem__("particles/fluid")), {"info", "resume", "export"}),
    "no positions": (_edit(lambda f: f.__delitem__("particles/fluid/position/value")),
                     {"info", "resume", "export"}),
    "no frame times": (_edit(lambda f: f.__delitem__("particles/fluid/position/time")),
                       {"info", "resume", "export"}),
    "mass of 40 particles": (_replace("particles/fluid/mass", np.ones(40)), {"info", "resume", "export"}),
    "no dimension": (_edit(lambda f: f["particles/fluid/box"].attrs.__delitem__("dimension")),
                     {"info", "resume", "export"}),
    "dimension 9": (_edit(lambda f: f["particles/fluid/box"].attrs.__setitem__("dimension", 9)),
                    {"info", "resume", "export"}),
    "no dt observable": (_edit(lambda f: f.__delitem__("observables/dt")), {"resume"}),
    "momentum in 3D": (_replace("observables/momentum/value", np.zeros((9, 3))), {"info", "resume", "export"}),
    "no /h5md": (_edit(lambda f: f.__delitem__("h5md")), {"info", "resume", "export"}),
    "another creator": (_edit(lambda f: f["h5md/creator"].attrs.__setitem__("name", np.bytes_(b"pysph"))),
                        {"info", "resume", "export"}),
    "cut in half": (_raw(lambda b: b.__delitem__(slice(len(b) // 2, None))), {"info", "resume", "export"}),
    "cut at 4 KiB": (_raw(lambda b: b.__delitem__(slice(4096, None))), {"info", "resume", "export"}),
    "header zeroed": (_raw(lambda b: b.__setitem__(slice(0, 512), bytes(512))), {"info", "resume", "export"}),
    "empty": (_raw(lambda b: b.clear()), {"info", "resume", "export"}),
    "20 bytes flipped in the metadata": (_flip(1, 20, 0.0, 0.05), {"info", "resume", "export"}),
    "200 bytes flipped": (_flip(2, 200, 0.0, 0.2), {"info", "resume", "export"}),
    "50 bytes flipped near the end": (_flip(5, 50, 0.8, 1.0), set()),
}


def _damaged(stopped, tmp_path, name):
    run = tmp_path / "run"
    shutil.copytree(stopped, run)
    DAMAGE[name][0](run / "trajectory.h5")
    return run


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _lines(result):
    return [line for line in result.output.splitlines() if line.strip()]


ARGS = {"info": ["info"], "resume": ["resume", "-q"], "export": ["export", "--format", "csv"], "report": ["report"]}


@pytest.mark.parametrize("name", list(DAMAGE))
def test_a_damaged_file_is_one_line_never_a_traceback(tmp_path, runs, name):
    """info, resume and export refuse the damage each must see with one line naming
    the file (exit 2); the rest answer cleanly; report skips a damaged run with a
    line and carries on.  A refused resume leaves the file byte for byte as it was."""
    stopped, _ = runs
    must_refuse = DAMAGE[name][1]
    for cmd in ("info", "resume", "export", "report"):
        run = _damaged(stopped, tmp_path / cmd, name)
        h5 = run / "trajectory.h5"
        before = _sha(h5)
        r = runner.invoke(app, [ARGS[cmd][0], str(run), *ARGS[cmd][1:]])
        assert r.exception is None or isinstance(r.exception, SystemExit), (cmd, repr(r.exception))
        assert "Traceback" not in r.output
        if cmd in must_refuse:
            assert r.exit_code == 2, (cmd, r.output)
            assert len(_lines(r)) == 1 and _lines(r)[0].startswith(f"error: {run}"), (cmd, r.output)
            if cmd == "resume":
                assert _sha(h5) == before, "a refused resume changed the file"
                assert not list(run.glob(".*.tmp")), "a refused resume left its rebuilt copy"
        else:
            assert r.exit_code in (0, 2), (cmd, r.output)
            if r.exit_code == 2:
                assert len(_lines(r)) == 1 and _lines(r)[0].startswith("error: "), (cmd, r.output)


def test_the_python_reader_names_the_damage(tmp_path, runs):
    stopped, _ = runs
    run = _damaged(stopped, tmp_path, "mass of 40 particles")
    with pytest.raises(DamagedTrajectory, match=r"trajectory\.h5: cannot read: .*particles/fluid/density/value "
                                                  r"has frames of shape \(100,\), not \(40,\)"):
        sphrun.load(run)


def test_a_changed_checkpoint_is_refused_by_its_checksum(tmp_path, runs):
    stopped, _ = runs
    run = _damaged(stopped, tmp_path, "checkpoint x moved 1 mm")
    r = runner.invoke(app, ["resume", str(run), "-q"])
    assert r.exit_code == 2 and "does not match the checksum written with it" in r.output, r.output
    assert "rebuilt from its data, that is not mended: the run cannot be continued, run it again with " \
           "--overwrite" in r.output.replace("\n", " "), r.output


def _frames(h5):
    """Each frame's positions, or None for a frame HDF5 cannot read back (its checksum)."""
    out = []
    with h5py.File(h5, "r") as f:
        ds = f["particles/fluid/position/value"]
        for k in range(ds.shape[0]):
            try:
                out.append(ds[k])
            except OSError:
                out.append(None)
    return out


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(where=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 255)), min_size=1, max_size=8))
@example(where=[(0.05, 1)])   # found by this test: resume's first write ("create attribute") had raised OSError
def test_random_flipped_bytes_never_traceback_nor_carry_on(tmp_path_factory, runs, where):
    """Bytes flipped anywhere: each command answers in one line or cleanly; a resume
    that succeeds writes the frames an undamaged resume writes, bit for bit (the
    frames before the checkpoint are as the damage left them: they carry no
    checksum, sphrun.integrity)."""
    stopped, done = runs
    tmp = tmp_path_factory.mktemp("flip")
    for cmd in ("info", "export", "resume"):
        run = tmp / cmd
        shutil.copytree(stopped, run)
        h5 = run / "trajectory.h5"
        b = bytearray(h5.read_bytes())
        for at, mask in where:
            b[int(at * len(b))] ^= mask
        h5.write_bytes(bytes(b))
        r = runner.invoke(app, [ARGS[cmd][0], str(run), *ARGS[cmd][1:]])
        assert r.exception is None or isinstance(r.exception, SystemExit), (cmd, repr(r.exception))
        assert r.exit_code in (0, 2), (cmd, r.output)
        if r.exit_code == 2:
            assert len(_lines(r)) == 1 and _lines(r)[0].startswith("error: "), (cmd, r.output)
        if cmd == "resume" and r.exit_code == 0:
            got, ref = _frames(h5), _frames(done / "trajectory.h5")
            assert len(got) == len(ref)
            with h5py.File(stopped / "trajectory.h5", "r") as f:
                first = int(f[f"checkpoint/{int(f['checkpoint'].attrs['current'])}"].attrs["frames"])
            for k in range(first, len(ref)):  # the frames the resume wrote
                assert got[k] is not None and np.array_equal(got[k], ref[k]), f"frame {k} differs after the resume"
