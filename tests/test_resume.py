"""Nothing lost: a run killed at a random point and resumed gives the same
trajectory, bit for bit, as a run that was never stopped."""

import json
import random
import shutil
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

import sphrun
from sphrun.errors import OutputError
from sphrun.runner import resume

from conftest import cfg_of, scene, wait_for_frames, write_yaml

SPHRUN = [sys.executable, "-m", "sphrun.cli"]


def _scene():
    return scene(2, particles__blocks__0__perturb={"pressure": 0.03, "velocity": 0.2},
                 physics={"gravity": [0.0, -9.81], "energy_equation": True},
                 boundaries=[{"kind": "box", "lo": [-1.0, -1.0], "hi": [2.0, 2.0]}],
                 time__end=4.0, output__frames=80)


def _frames(path):
    with h5py.File(path, "r") as f:
        fl = f["particles/fluid"]
        out = {n: fl[n]["value"][...] for n in ("position", "velocity", "density", "pressure", "internal_energy")}
        out["time"] = fl["position/time"][...]
        out["step"] = fl["position/step"][...]
        for n in ("kinetic_energy", "dt", "cfl", "thermal_energy"):
            out["obs_" + n] = f["observables"][n]["value"][...]
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref"
    res = sphrun.run(cfg_of(_scene()), out)
    assert res.status == "completed"
    return _frames(out / "trajectory.h5")


def test_sigkill_then_resume_is_bit_for_bit(tmp_path, reference):
    cfg_path = write_yaml(tmp_path / "s.yaml", _scene())
    out = tmp_path / "killed"
    proc = subprocess.Popen([*SPHRUN, "run", str(cfg_path), "-o", str(out), "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    # wait until a random number of frames is on disk, then kill at once
    h5 = out / "trajectory.h5"
    wait_for_frames(h5, random.randint(3, 40))
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    with h5py.File(h5, "r") as f:  # readable, with its frames up to the last flush
        n_before = f["particles/fluid/position/value"].shape[0]
        assert f["parameters"].attrs["status"] == "running"
    assert 1 <= n_before < len(reference["time"])
    res = resume(out)
    assert res.status == "completed"
    got = _frames(h5)
    for key, ref in reference.items():
        assert got[key].shape == ref.shape, key
        assert np.array_equal(got[key], ref), key
    assert sphrun.load(out).status == "completed"


def test_sigterm_then_cli_resume(tmp_path, reference):
    """SIGTERM: exit 143, a last frame and checkpoint at the stop; `sphrun resume`
    then writes the remaining frames exactly as the uninterrupted run did."""
    cfg_path = write_yaml(tmp_path / "s.yaml", _scene())
    out = tmp_path / "term"
    proc = subprocess.Popen([*SPHRUN, "run", str(cfg_path), "-o", str(out), "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for_frames(out / "trajectory.h5", 4)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert proc.returncode == 143
    assert sphrun.load(out).status == "interrupted"
    p = subprocess.run([*SPHRUN, "resume", str(out), "-q"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    got = _frames(out / "trajectory.h5")
    # every frame of the reference, identical, plus at most the one written at the stop
    idx = np.searchsorted(got["step"], reference["step"])
    assert np.array_equal(got["step"][idx], reference["step"])
    assert len(got["step"]) - len(reference["step"]) in (0, 1)
    for key in ("position", "velocity", "density", "pressure", "internal_energy", "time"):
        assert np.array_equal(got[key][idx], reference[key]), key
    for key in ("obs_kinetic_energy", "obs_dt", "obs_cfl", "obs_thermal_energy"):
        assert np.array_equal(got[key], reference[key]), key


def test_max_steps_stop_can_be_resumed(tmp_path, reference):
    out = tmp_path / "ms"
    sphrun.run(cfg_of(_scene()), out, max_steps=150)
    res = resume(out)
    assert res.status == "completed"
    got = _frames(out / "trajectory.h5")
    for key, ref in reference.items():
        assert np.array_equal(got[key], ref), key


def test_resume_refuses_a_completed_run(tmp_path):
    out = tmp_path / "done"
    sphrun.run(cfg_of(scene(2, time__end=0.01)), out)
    with pytest.raises(OutputError, match="end time"):
        resume(out)
    with pytest.raises(OutputError, match="no trajectory"):
        resume(tmp_path / "nothing")


def test_same_seed_same_trajectory(tmp_path, reference):
    """Determinism across processes: a second run from scratch is identical."""
    out = tmp_path / "again"
    sphrun.run(cfg_of(_scene()), out)
    got = _frames(out / "trajectory.h5")
    for key, ref in reference.items():
        assert np.array_equal(got[key], ref), key


def test_resume_refuses_a_config_that_is_not_the_runs(tmp_path):
    """`sphrun run OTHER.yaml --resume` and `sphrun resume` after an edit of the
    folder's config.yaml: one line naming the keys that differ, nothing resumed;
    --ignore-config resumes the run as it started; a different thread count is no
    difference (the files do not depend on it)."""
    import subprocess
    import sys

    from conftest import write_yaml

    cmd = [sys.executable, "-m", "sphrun.cli"]
    a = write_yaml(tmp_path / "a.yaml", _scene())
    other = _scene()
    other["time"]["end"] = other["time"]["end"] * 2
    b = write_yaml(tmp_path / "b.yaml", {**other, "name": _scene().get("name", "a")})
    out = tmp_path / "r"
    assert subprocess.run([*cmd, "run", str(a), "-o", str(out), "-q", "--max-steps", "20"],
                          capture_output=True, timeout=600).returncode == 0
    steps = sphrun.load(out).summary["steps"]

    def refused(args, *words):
        p = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=600)
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
        for w in words:
            assert w in lines[0], (w, lines[0])
        assert sphrun.load(out).summary["steps"] == steps  # nothing resumed

    refused(["run", str(b), "-o", str(out), "--resume", "-q", "--max-steps", "30"],
            "the config given differs from the config the run started with (time.end)", "--ignore-config")
    cfg = (out / "config.yaml").read_text()
    (out / "config.yaml").write_text(cfg.replace("hdx: 1.3", "hdx: 2.0"))
    refused(["resume", str(out), "-q", "--max-steps", "30"], "config.yaml differs", "(kernel.hdx)")
    p = subprocess.run([*cmd, "resume", str(out), "-q", "--max-steps", "30", "--ignore-config"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and sphrun.load(out).summary["steps"] == 30, p.stderr
    (out / "config.yaml").write_text(cfg)
    p = subprocess.run([*cmd, "run", str(a), "-o", str(out), "--resume", "-q", "--max-steps", "40",
                        "--threads", "1"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and sphrun.load(out).summary["steps"] == 40, p.stderr


def test_a_run_killed_after_its_last_checkpoint_is_finished_by_resume(tmp_path):
    """Killed between the last frame's checkpoint and the final status: the file
    says running and summary.json is missing.  resume writes what the kill cut
    off (status completed, the summary) and changes no frame."""
    out = tmp_path / "k"
    res = sphrun.run(cfg_of(_scene()), out)
    assert res.status == "completed"
    before = _frames(out / "trajectory.h5")
    with h5py.File(out / "trajectory.h5", "r+") as f:
        f["parameters"].attrs["status"] = "running"
    (out / "summary.json").unlink()
    again = resume(out)
    assert again.status == "completed" and again.steps == res.steps
    assert sphrun.load(out).status == "completed" and (out / "summary.json").exists()
    after = _frames(out / "trajectory.h5")
    assert all(np.array_equal(before[k], after[k]) for k in before)
    with pytest.raises(OutputError, match="end time"):
        resume(out)  # now it is marked completed


def _same_as_reference(got, reference):
    """Every frame and step of the reference, bit for bit, plus at most the one frame
    written where a SIGINT or SIGTERM stopped the run."""
    idx = np.searchsorted(got["step"], reference["step"])
    assert np.array_equal(got["step"][np.minimum(idx, len(got["step"]) - 1)], reference["step"])
    assert len(got["step"]) - len(reference["step"]) in (0, 1)
    for key in ("position", "velocity", "density", "pressure", "internal_energy", "time"):
        assert np.array_equal(got[key][idx], reference[key]), key
    for key in ("obs_kinetic_energy", "obs_dt", "obs_cfl", "obs_thermal_energy"):
        assert np.array_equal(got[key], reference[key]), key


TRIALS = 15


def test_signals_at_random_moments_resume_bit_for_bit_or_refuse_in_one_line(tmp_path, reference):
    """SIGKILL, SIGINT or SIGTERM at a random moment (uniform over the run's
    wall time as a process: the interpreter's start, the engine's start-up, frame and
    checkpoint writes, the final status): the run's folder is one that `sphrun resume`
    continues to the reference trajectory bit for bit, or one it refuses in one line,
    after which `sphrun run --overwrite` gives the reference."""
    import time

    from conftest import write_yaml

    cfg_path = write_yaml(tmp_path / "s.yaml", _scene())
    t0 = time.perf_counter()
    full = subprocess.run([*SPHRUN, "run", str(cfg_path), "-o", str(tmp_path / "full"), "-q"], capture_output=True,
                          timeout=600)
    wall = time.perf_counter() - t0
    assert full.returncode == 0
    rng = random.Random(20261217)
    outcomes = {}
    for trial in range(TRIALS):
        sig = rng.choice([signal.SIGKILL, signal.SIGINT, signal.SIGTERM])
        delay = rng.uniform(0.0, wall)
        out = tmp_path / f"t{trial}"
        proc = subprocess.Popen([*SPHRUN, "run", str(cfg_path), "-o", str(out), "-q"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=300)
        what = f"trial {trial}: {signal.Signals(sig).name} at {delay:.2f} s, exit {proc.returncode}"
        assert "Traceback" not in err, (what, err)
        # -2 / -15: the signal's default action, in the moments the interpreter starts or exits
        # without Python's handlers (the run's folder must be as good as ever)
        expected = {signal.SIGKILL: {-9}, signal.SIGINT: {130, -2}, signal.SIGTERM: {143, -15}}[sig] | {0}
        assert proc.returncode in expected, (what, err)
        p = subprocess.run([*SPHRUN, "resume", str(out), "-q"], capture_output=True, text=True, timeout=600)
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        if p.returncode == 0:
            kind = "resumed"
        else:
            assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, (what, p.stderr)
            if "reached its end time" in lines[0]:
                kind = "finished before the signal"
            else:
                assert any(w in lines[0] for w in ("no trajectory.h5", "before its first frame", "run it again")), \
                    (what, lines[0])
                kind = "refused, then run again"
                again = subprocess.run([*SPHRUN, "run", str(cfg_path), "-o", str(out), "-q", "--overwrite"],
                                       capture_output=True, text=True, timeout=600)
                assert again.returncode == 0, (what, again.stderr)
        _same_as_reference(_frames(out / "trajectory.h5"), reference)
        outcomes[kind] = outcomes.get(kind, 0) + 1
    print(f"\n{TRIALS} trials, all passed: " + ", ".join(f"{v} {k}" for k, v in sorted(outcomes.items())))


STRACE = shutil.which("strace")


@pytest.mark.skipif(STRACE is None, reason="needs strace, whose fault injection kills the run at one HDF5 write")
def test_a_kill_at_any_of_the_last_writes_of_a_frames_flush_resumes_bit_for_bit(tmp_path, reference):
    """SIGKILL as the run enters each of the last HDF5 writes (pwrite64) before the
    superblock in a frame's flush, by strace's fault injection: the write never
    reaches the file, as when a kill lands there.  Those writes are the /xdmf
    group's new metadata, and such a kill leaves it pointing at blocks never
    written (sphrun.repair): at random writes of this run, 8 kills in 80 did, and
    `sphrun resume` refused each file.  Now every such folder resumes to the
    reference bit for bit, the summary naming the rebuild; at least one kill here
    must need it, or the test no longer reaches the fault it is about."""
    cfg_path = write_yaml(tmp_path / "s.yaml", _scene())
    trace = tmp_path / "writes.txt"
    inject = [STRACE, "-f", "-qq", "-e", "trace=pwrite64"]
    traced = subprocess.run([*inject, "-o", str(trace), *SPHRUN, "run", str(cfg_path), "-o", str(tmp_path / "traced"),
                             "-q"], capture_output=True, timeout=600)
    assert traced.returncode == 0, traced.stderr
    writes = [line for line in trace.read_text().splitlines() if "pwrite64(" in line]
    # HDF5 writes the superblock (96 bytes at offset 0: the end of the file's allocated space)
    # at the end of a flush that allocated; one in the middle of the run, frames and xdmf links there
    superblock = [k + 1 for k, line in enumerate(writes) if line.endswith(", 96, 0) = 96")]
    last = superblock[len(superblock) // 2]
    rebuilt = 0
    for k in range(last - 6, last):
        out = tmp_path / f"k{k}"
        cut = subprocess.run([*inject, "-o", "/dev/null", "-e", f"inject=pwrite64:signal=SIGKILL:when={k}", *SPHRUN,
                              "run", str(cfg_path), "-o", str(out), "-q"], capture_output=True, text=True, timeout=600)
        assert cut.returncode == -9, (k, cut.stderr)
        p = subprocess.run([*SPHRUN, "resume", str(out), "-q"], capture_output=True, text=True, timeout=600)
        assert p.returncode == 0 and "Traceback" not in p.stderr, (k, p.stderr)
        _same_as_reference(_frames(out / "trajectory.h5"), reference)
        notes = json.loads((out / "summary.json").read_text())["warnings"]
        rebuilt += any("rebuilt from its data" in w for w in notes)
        assert [p.name for p in out.iterdir() if p.name.endswith(".tmp")] == []
    assert rebuilt >= 1, f"none of the kills at writes {last - 6}..{last - 1} of {len(writes)} damaged the file"


def test_a_signal_while_the_start_is_reported_stops_the_run_as_in_the_engines_start_up(tmp_path):
    """A SIGTERM that lands in the start-up callback (the CLI's progress line, just
    after the trajectory file is made) stops the run as one in the engine's
    start-up does: StoppedAtStart with its one-line reason, and the file marked
    interrupted, not a traceback."""
    import os

    from sphrun.runner import StoppedAtStart, run

    cfg = cfg_of(scene(2, time__end=0.01))
    with pytest.raises(StoppedAtStart, match="stopped by SIGTERM during the engine's start-up, before the first"):
        run(cfg, tmp_path / "r", on_start=lambda sim: os.kill(os.getpid(), signal.SIGTERM))
    with h5py.File(tmp_path / "r" / "trajectory.h5", "r") as f:
        assert f["parameters"].attrs["status"] == "interrupted"


@pytest.mark.parametrize("sig, code", [(signal.SIGKILL, -9), (signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_in_the_engines_start_up_leaves_a_folder_every_command_reads(tmp_path, sig, code):
    """Signalled once the file exists but before its first frame (the engine's
    start-up): info reads it, resume refuses it in one line, report over the parent
    folder skips it and still reports the good run beside it; a new run replaces it."""
    import time

    from conftest import write_yaml

    cfg_path = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.01))
    good = tmp_path / "runs" / "good"
    assert subprocess.run([*SPHRUN, "run", str(cfg_path), "-o", str(good), "-q"], capture_output=True,
                          timeout=600).returncode == 0
    out = tmp_path / "runs" / "cut"
    proc = subprocess.Popen([*SPHRUN, "run", str(cfg_path), "-o", str(out), "-q"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline:  # the file complete with its status, no frame yet
        try:
            with h5py.File(out / "trajectory.h5", "r", locking=False) as f:
                if "status" in f["parameters"].attrs:
                    break
        except (OSError, KeyError):
            pass
        time.sleep(0.0005)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code and "Traceback" not in err, err
    frames = len(sphrun.load(out).time)
    if sig != signal.SIGKILL and frames == 0:
        assert sphrun.load(out).status == "interrupted"
        assert f"stopped by {signal.Signals(sig).name} during the engine's start-up" in err
    p = subprocess.run([*SPHRUN, "info", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    p = subprocess.run([*SPHRUN, "resume", str(out), "-q"], capture_output=True, text=True, timeout=300)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    if frames == 0:
        assert p.returncode == 2 and len(lines) == 1 and "before its first frame" in lines[0], p.stderr
    else:  # the first frame was out before the signal landed: it resumes
        assert p.returncode == 0, p.stderr
    p = subprocess.run([*SPHRUN, "report", str(tmp_path / "runs")], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    assert (good / "report.html").is_file()
    assert subprocess.run([*SPHRUN, "run", str(cfg_path), "-o", str(out), "-q", "--overwrite"], capture_output=True,
                          timeout=600).returncode == 0


def test_a_kill_while_the_trajectory_is_created_leaves_no_half_made_file(tmp_path):
    """SIGKILL while HDF5 writes the new trajectory's first metadata (the moment the
    CI's random trials once hit: a file of 96 bytes whose superblock promised 2048):
    the folder holds no trajectory.h5, resume says so in one line, and the next run
    removes the temporary file the kill left, and only that (not a user's file of a
    similar name)."""
    from conftest import write_yaml

    cfg_path = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.01))
    out = tmp_path / "cut"
    kill_inside = ("import os, signal, sys\n"
                   "from sphrun import io\n"
                   "create = io.TrajectoryWriter._create\n"
                   "def killed(self, *a):\n"
                   "    create(self, *a)\n"
                   "    os.kill(os.getpid(), signal.SIGKILL)\n"
                   "io.TrajectoryWriter._create = killed\n"
                   "from sphrun.cli import main\n"
                   f"sys.argv = ['sphrun', 'run', {str(cfg_path)!r}, '-o', {str(out)!r}, '-q']\n"
                   "main()\n")
    p = subprocess.run([sys.executable, "-c", kill_inside], capture_output=True, text=True, timeout=600)
    assert p.returncode == -signal.SIGKILL, p.stderr
    left = sorted(q.name for q in out.iterdir())
    assert "trajectory.h5" not in left
    assert [n for n in left if n.startswith(".trajectory.h5.") and n.endswith(".tmp")], left
    p = subprocess.run([*SPHRUN, "resume", str(out), "-q"], capture_output=True, text=True, timeout=300)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "no trajectory.h5" in lines[0], p.stderr
    users = out / ".trajectory.h5.my-notes.tmp"
    users.write_text("mine")
    p = subprocess.run([*SPHRUN, "run", str(cfg_path), "-o", str(out), "-q", "--overwrite"], capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    left = sorted(q.name for q in out.iterdir() if q.name.endswith(".tmp"))
    assert left == [users.name] and users.read_text() == "mine"
    assert sphrun.load(out).status == "completed"


def test_a_start_up_signal_python_drops_in_a_finaliser_is_raised_after_it(capsys):
    """A signal whose handler runs inside a __del__ (numba and llvmlite free objects
    all through the engine's load): Python would print the exception with a
    traceback and drop it, and the run would go on as if never signalled.  The
    start-up guard keeps it quiet and raises it at its next check."""
    import os
    import time

    from sphrun.runner import _Signalled, _StartSignals

    class Finaliser:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here, inside __del__

    before = signal.getsignal(signal.SIGINT)  # (ignored where the suite runs as a background job)
    with _StartSignals() as guard:
        Finaliser()  # freed at once: the signal lands in its __del__
        went_on = True
        with pytest.raises(_Signalled, match="SIGINT"):
            guard.check()
    assert went_on and "Traceback" not in capsys.readouterr().err
    assert signal.getsignal(signal.SIGINT) is before


def test_a_start_up_signal_wrapped_by_compiled_code_is_still_the_signal():
    """Raised inside a callback from compiled code (numba unpickling the engine's
    constants as the signal lands), the signal's exception surfaces as the cause of
    a SystemError ("returned a result with an exception set"): it is still a stop
    by that signal, as is any error once the start-up guard has seen a signal."""
    from sphrun.runner import _Signalled, _StartSignals, _start_stop

    try:
        try:
            raise _Signalled(signal.SIGTERM)
        except _Signalled as inner:
            raise SystemError("CPUDispatcher returned a result with an exception set") from inner
    except SystemError as exc:
        assert _start_stop(exc) == signal.SIGTERM
    assert _start_stop(ValueError("a bad scene")) is None
    with _StartSignals() as guard:
        guard.pending = signal.SIGINT
        assert _start_stop(ValueError("after the signal"), guard) == signal.SIGINT


@pytest.mark.slow
def test_the_run_that_compiles_its_engine_is_bit_for_bit_the_run_that_loads_it(tmp_path):
    """The first run of a variant (a new cache folder: it compiles the engine) and
    the same run again (it loads the engine from the cache) write the same frames,
    observables and checkpoints, bit for bit, so a resume of a first run is too.
    Taylor-Green (Wendland kernel, transport velocity, periodic axes): compiled in
    the running process, its accelerations were 1.7e-13 apart from the cached
    engine's after the first evaluation."""
    import os

    env = {**os.environ, "SPHRUN_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_NUM_THREADS": "1"}
    cfg = sphrun.__path__[0] + "/configs/validation/taylor_green.yaml"
    outs = [tmp_path / "first", tmp_path / "again"]
    for out in outs:
        p = subprocess.run([*SPHRUN, "run", cfg, "-o", str(out), "-q", "--set", "particles.spacing=0.04",
                            "--set", "time.end=0.02", "--set", "output.frames=3"],
                           capture_output=True, text=True, timeout=900, env=env)
        assert p.returncode == 0, p.stderr
    import json

    assert [json.loads((o / "summary.json").read_text())["engine_cached"] for o in outs] == [False, True]

    def arrays(path):
        out = {}
        with h5py.File(path / "trajectory.h5", "r") as f:
            def visit(name, obj):
                if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f" and name.split("/")[0] in (
                        "particles", "observables", "checkpoint"):
                    out[name] = obj[...]
            f.visititems(visit)
        return out

    a, b = arrays(outs[0]), arrays(outs[1])
    assert a.keys() == b.keys() and any(k.startswith("checkpoint") for k in a)
    assert any(k.endswith("kinetic_energy/value") for k in a)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
