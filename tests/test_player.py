"""player.html: the report's offline particle viewer.  Its inlined frames are the
trajectory's (thinned as it says), and headless Chromium draws them: every
point, the chosen field and frame, boundary particles grey, walls as lines."""

import base64
import shutil
import subprocess

import numpy as np
import pytest

import sphrun
from sphrun import player
from sphrun.report import report_run

from conftest import cfg_of, funnel_scene

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("player") / "r"
    sphrun.run(cfg_of(funnel_scene(frames=4)), out)
    report_run(out)
    return sphrun.load(out)


def _f32(b64):
    return np.frombuffer(base64.b64decode(b64), np.float32)


def test_inlined_frames_are_the_trajectory(run):
    d = player.player_data(run, run.scene())
    assert d["n"] == run.n and d["times"] == run.time.tolist()
    pos = _f32(d["positions"]).reshape(len(run.time), run.n, 3)
    assert np.array_equal(pos[:, :, :2], run.position.astype(np.float32)) and np.all(pos[:, :, 2] == 0)
    speed = _f32(d["fields"]["speed"]).reshape(len(run.time), run.n)
    assert np.allclose(speed, np.linalg.norm(run.velocity, axis=2), rtol=1e-6)
    assert set(d["fields"]) == {"speed", "density", "pressure"}
    fluid = np.frombuffer(base64.b64decode(d["fluid"]), np.uint8)
    assert fluid.sum() == run.fluid < run.n
    assert len(d["walls"]) == 2  # the funnel's two walls
    # colour ranges over the fluid only (the walls' particles at rest would pin speed's minimum)
    assert d["ranges"]["density"][0] == pytest.approx(run.density[:, : run.fluid].min(), rel=1e-6)


def test_large_runs_are_thinned_and_say_so(run, monkeypatch):
    monkeypatch.setattr(player, "MAX_FRAMES", 2)
    monkeypatch.setattr(player, "MAX_POINTS", 50)
    d = player.player_data(run, run.scene())
    assert d["times"] == [run.time[0], run.time[-1]] and d["frames_total"] == len(run.time)
    assert d["stride"] == -(-run.n // 50) and d["n"] == len(range(0, run.n, d["stride"]))


def _chromium(url: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=4000",
                           *args, url], capture_output=True, timeout=120)


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed: apt install chromium")
def test_chromium_draws_the_frame_and_field_asked_for(run, tmp_path):
    import matplotlib.image as mpimg

    page = run.path.parent / "player.html"
    url = page.as_uri() + "?frame=2&field=pressure"
    dom = _chromium(url, "--dump-dom").stdout.decode()
    assert f"frame 2 t={float(run.time[2])!r} points {run.n} field pressure" in dom
    shot = tmp_path / "shot.png"
    _chromium(url, "--window-size=1100,760", f"--screenshot={shot}")
    img = (mpimg.imread(shot)[..., :3] * 255).round().astype(int)
    canvas = img[40:680, :1000].reshape(-1, 3)
    grey = np.all(np.abs(canvas - 140) <= 1, axis=1).sum()  # boundary particles (#8c8c8c)
    wall = np.all(np.abs(canvas - 68) <= 10, axis=1).sum()  # the funnel's lines (#444, anti-aliased)
    coloured = (np.ptp(canvas, axis=1) > 60).sum()          # viridis: fluid particles
    assert grey > 200 and wall > 60 and coloured > 1000, (grey, wall, coloured)
