"""The command line: exit codes, output folders, summaries, interruption, shipped configs."""

import signal
import subprocess
import sys

import pytest

import sphrun
from sphrun.config import load_config

from conftest import ROOT, scene, wait_for_frames, write_yaml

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
    for f in ("trajectory.h5", "trajectory.xmf", "config.yaml", "summary.json"):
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
    assert tr.summary["steps"] == 3 and "max_steps" in tr.status_reason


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


@pytest.mark.slow
def test_every_shipped_config_runs_two_steps(tmp_path):
    """Smoke test: each config in configs/ validates and takes two steps cleanly."""
    paths = sorted(p for p in (ROOT / "configs").rglob("*.yaml") if "sweeps" not in p.parts)
    assert paths
    for path in paths:
        cfg = load_config(path)
        res = sphrun.run(cfg, tmp_path / path.stem, max_steps=2, source=str(path))
        assert res.status == "completed" and res.steps == 2, (path, res.reason)
