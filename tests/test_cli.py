"""The command line: exit codes, output folders, summaries, interruption, shipped configs."""

import json
import os
import signal
import subprocess
import sys

import pytest

import sphrun
from sphrun.config import load_config

from conftest import ROOT, scene, wait_for_frames, write_yaml
from readers import check_frames, paraview_available, read_meshio, read_paraview, read_pyvista, read_vtk

SPHRUN = [sys.executable, "-m", "sphrun.cli"]


def sh(*args, cwd=None):
    return subprocess.run([*SPHRUN, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture
def tiny(tmp_path):
    return write_yaml(tmp_path / "tiny.yaml", scene(2, particles__blocks__0__perturb={"pressure": 0.02},
                                                    time__end=0.01, output__frames=2))


def test_run_writes_results_and_summary(tmp_path, tiny):
    p = sh("run", tiny, "--results", tmp_path / "res", "-q")
    assert p.returncode == 0, p.stderr
    out = tmp_path / "res" / "test"
    for f in ("trajectory.h5", "trajectory.xdmf", "config.yaml", "summary.json"):
        assert (out / f).exists()
    for word in ("status", "completed", "particle-steps/s", "max CFL", "energy drift", "momentum"):
        assert word in p.stdout


def test_existing_results_need_overwrite(tmp_path, tiny):
    out = tmp_path / "o"
    assert sh("run", tiny, "-o", out, "-q").returncode == 0
    before = (out / "trajectory.h5").stat().st_mtime_ns
    p = sh("run", tiny, "-o", out, "-q")
    assert p.returncode == 2
    assert "--overwrite" in p.stderr and "Traceback" not in p.stderr
    assert (out / "trajectory.h5").stat().st_mtime_ns == before
    assert sh("run", tiny, "-o", out, "-q", "--overwrite").returncode == 0


def test_unwritable_output_is_a_clean_error(tmp_path, tiny):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = sh("run", tiny, "-o", blocker / "sub", "-q")
    assert p.returncode == 2 and "Traceback" not in p.stderr and "cannot write" in p.stderr


def test_unstable_run_exits_3(tmp_path):
    cfg = write_yaml(tmp_path / "u.yaml", scene(2, particles__blocks__0__perturb={"pressure": 0.05},
                                               time={"end": 1.0, "dt": 0.05}, physics={"artificial_viscosity": None}))
    p = sh("run", cfg, "-o", tmp_path / "u", "-q")
    assert p.returncode == 3
    assert "unstable" in p.stdout
    assert sphrun.load(tmp_path / "u").status == "unstable"


def test_max_steps_and_set(tmp_path, tiny):
    p = sh("run", tiny, "-o", tmp_path / "m", "-q", "--max-steps", "3", "--set", "time.end=5")
    assert p.returncode == 0, p.stderr
    tr = sphrun.load(tmp_path / "m")
    assert tr.summary["steps"] == 3 and tr.status == "stopped"
    assert tr.status_reason.startswith("at the step cap --max-steps = 3, t = ")
    assert "status        stopped  (at the step cap --max-steps = 3" in p.stdout
    # the step cap is not the end: resume goes on to time.end
    p = sh("resume", tmp_path / "m", "-q", "--max-steps", "6")
    assert p.returncode == 0 and sphrun.load(tmp_path / "m").summary["steps"] == 6, p.stderr


def test_version_and_help_read_like_a_cli():
    from sphrun import __version__

    p = sh("--version")
    assert p.returncode == 0 and p.stdout.strip() == f"sphrun {__version__}"
    assert sh("version").stdout == p.stdout
    for cmd in ("run", "reproduce", "report", "sweep"):
        h = sh(cmd, "--help")
        assert h.returncode == 0 and "<bool>" not in h.stdout, cmd  # flags take no value
    h = sh("reproduce", "--help").stdout
    assert "--overwrite  " in h and "replace earlier runs" in h and "animation.gif" in h
    assert "--version" in sh("--help").stdout


def test_a_batch_job_sees_progress_lines(tmp_path, tiny):
    """stderr redirected (a cluster job, nohup, CI): plain progress lines, at the
    set-up stage and every SPHRUN_PROGRESS_SECONDS, instead of nothing until the end."""
    env = {**os.environ, "SPHRUN_PROGRESS_SECONDS": "0"}
    p = subprocess.run([*SPHRUN, "run", str(tiny), "-o", str(tmp_path / "b")], capture_output=True, text=True,
                       timeout=600, env=env)
    assert p.returncode == 0, p.stderr
    lines = p.stderr.splitlines()
    assert lines[0].startswith("test  0.0%  setting up")
    assert any("engine" in line for line in lines[1:3])  # compiling it, or loading it from the cache
    steps = [line for line in lines if " step " in line and "dt=" in line]
    assert len(steps) >= 2 and steps[-1].startswith("test  100.0%")
    assert "\x1b" not in p.stderr  # no terminal control codes in a log
    assert "engine loaded from the cache" in p.stdout or "compiling the engine for this scene" in p.stdout
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert 0 < summary["output_time"] < summary["wall_time"]  # the frames' writing, part of the wall time
    assert f"frames and checkpoints written in {summary['output_time']:.2f} s" in p.stdout


def test_info_and_check(tmp_path, tiny):
    assert sh("run", tiny, "-o", tmp_path / "i", "-q").returncode == 0
    p = sh("info", tmp_path / "i")
    assert p.returncode == 0 and "completed" in p.stdout and "numba_version" in p.stdout
    p = sh("check", tiny)
    assert p.returncode == 0 and "ok" in p.stdout and "Tait" in p.stdout
    p = sh("info", tmp_path / "nothing")
    assert p.returncode == 2


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_stops_cleanly_and_marks_the_file(tmp_path, sig, code):
    cfg = write_yaml(tmp_path / "long.yaml", scene(2, particles__blocks__0__perturb={"pressure": 0.02},
                                                  time={"end": 100.0}, output__frames=100000))
    out = tmp_path / "long"
    proc = subprocess.Popen([*SPHRUN, "run", str(cfg), "-o", str(out), "-q"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    wait_for_frames(out / "trajectory.h5", 3)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    tr = sphrun.load(out)
    assert tr.status == "interrupted" and sig.name in tr.status_reason
    assert "Traceback" not in stderr
    assert tr.time[-1] > 0


SHIPPED = sorted(p for p in (ROOT / "configs").rglob("*.yaml") if "sweeps" not in p.parts)


def test_the_configs_are_shipped():
    assert len(SHIPPED) >= 20 and ROOT / "configs" / "funnel.yaml" in SHIPPED


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.relative_to(ROOT / "configs").with_suffix("").as_posix())
def test_every_shipped_config_runs_two_steps(tmp_path, path):
    """Smoke test: each config in configs/ validates, takes two steps cleanly, and
    its output opens in the readers people use, with the right points and fields
    (one test a config, so that the suite's workers share them)."""
    cfg = load_config(path)
    res = sphrun.run(cfg, tmp_path / path.stem, max_steps=2, source=str(path))
    assert res.status == "stopped" and res.steps == 2, (path, res.reason)
    assert res.reason.startswith("at the step cap --max-steps = 2")
    tr = sphrun.load(tmp_path / path.stem)
    for reader in (read_vtk, read_meshio, read_pyvista):
        check_frames(reader(tr.path.with_suffix(".xdmf")), tr)
    if paraview_available():
        got = read_paraview([tr.path.with_suffix(".xdmf")])
        check_frames([f[:3] for f in got[tr.path.with_suffix(".xdmf")]], tr)
