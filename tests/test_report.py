"""Paper reproduction and reports: every figure and metric exists, stability runs are stable."""

from pathlib import Path

import pytest

import sphrun
from sphrun.paper import PAPER_RUNS, STABILITY_RUNS, reproduce
from sphrun.pages import html_page, html_table, link, md_table
from sphrun.report import report_run, write_index

from conftest import cfg_of, scene

# Bounds for the stability runs of the paper (no external force, section V-B),
# at the CI end time: the CFL number far below the paper's bound of 1, energy
# conserved to 1e-6 of its scale, density within 1 % of rho0, nothing escapes.
STABILITY_BOUNDS = {"max_cfl": 0.01, "energy_drift": 1e-6, "max_density_deviation": 0.01}


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    reports, wall = reproduce(out, end_scale=0.05, animate=False)
    return out, reports, wall


@pytest.mark.slow
def test_every_paper_run_has_its_figures_and_report(paper):
    out, reports, wall = paper
    assert len(reports) == len(PAPER_RUNS)
    for rep in reports:
        d = rep.metrics.path
        for f in ("snapshots.png", "timeseries.png", "report.md", "report.html", "summary.json"):
            assert (d / f).stat().st_size > 1000 or f == "summary.json", (d, f)
        html = (d / "report.html").read_text()
        probes = (d / "probes.png").exists()  # the funnel samples its outflow
        assert probes == (rep.metrics.name == "funnel"), d
        assert html.count("data:image/png;base64,") == 2 + probes  # self-contained
        assert (d / "player.html").stat().st_size > 1000 and 'href="player.html"' in html
        md = (d / "report.md").read_text()
        for col in ("max CFL", "energy drift", "escaped", "NaN-free", "particle-steps/s", "verdict"):
            assert col in md
    index = (out / "index.md").read_text()
    for rep in reports:
        assert rep.metrics.name in index
    assert (out / "index.html").exists()


@pytest.mark.slow
def test_stability_runs_are_stable_within_bounds(paper):
    out, reports, wall = paper
    by_name = {r.metrics.name: r.metrics for r in reports}
    for name in STABILITY_RUNS:
        m = by_name[name]
        assert m.stable, (name, m.checks)
        assert m.max_cfl <= STABILITY_BOUNDS["max_cfl"], (name, m.max_cfl)
        assert abs(m.energy_drift) <= STABILITY_BOUNDS["energy_drift"], (name, m.energy_drift)
        assert m.max_density_deviation <= STABILITY_BOUNDS["max_density_deviation"], name
        assert m.escaped == 0 and m.finite


@pytest.mark.slow
def test_every_paper_run_is_stable(paper):
    out, reports, wall = paper
    for r in reports:
        assert r.metrics.stable, (r.metrics.name, r.metrics.checks)


def test_verdict_flags_an_unstable_run(tmp_path):
    data = scene(2, particles__blocks__0__perturb={"pressure": 0.05}, time={"end": 1.0, "dt": 0.05},
                 physics={"artificial_viscosity": None})
    sphrun.run(cfg_of(data), tmp_path / "bad")
    rep = report_run(tmp_path / "bad")
    assert not rep.metrics.stable
    assert rep.metrics.checks["completed"] is False
    assert "NOT stable" in (tmp_path / "bad" / "report.md").read_text()


def test_animation_on_request(tmp_path):
    sphrun.run(cfg_of(scene(2, time__end=0.01, output__frames=3)), tmp_path / "a")
    rep = report_run(tmp_path / "a", animate=True)
    gif = tmp_path / "a" / "animation.gif"
    assert gif.exists() and gif.read_bytes()[:3] == b"GIF"
    files = write_index([rep], tmp_path)
    assert all(f.exists() for f in files)


def test_tables_and_pages_of_every_report(tmp_path):
    assert md_table(("a", "b"), [["1", "x|y"]]) == ["| a | b |", "|---|---|", "| 1 | x\\|y |"]
    html = html_table(("a", "b"), [["<1>", "2"], ["3", "4"]],
                      markup=lambda i, j, t: f"<i>{t}</i>" if (i, j) == (1, 0) else t)
    assert html == ("<table><tr><th>a</th><th>b</th></tr>\n<tr><td>&lt;1&gt;</td><td>2</td></tr>\n"
                    "<tr><td><i>3</i></td><td>4</td></tr>\n</table>")
    page = html_page("t<", ["<p>x</p>"], css=".ok{color:#070}")
    assert page.startswith("<!DOCTYPE html><html><head><meta charset='utf-8'><title>t&lt;</title><style>body{")
    assert ".ok{color:#070}</style></head><body>\n<p>x</p>\n</body></html>\n" in page
    (tmp_path / "a").mkdir()
    assert link(tmp_path / "a" / "f.png", tmp_path) == Path("a/f.png")
    assert link(tmp_path / "f.png", tmp_path / "a") == tmp_path / "f.png"


def _tables(markdown: str) -> list[int]:
    """The column count of each table a CommonMark + GFM-tables parser finds."""
    from markdown_it import MarkdownIt

    tokens = MarkdownIt("commonmark").enable("table").parse(markdown)
    counts, cols = [], None
    for t in tokens:
        if t.type == "table_open":
            cols = 0
        elif t.type == "th_open" and cols is not None:
            cols += 1
        elif t.type == "thead_close":
            counts.append(cols)
            cols = None
    return counts


def test_index_and_reports_read_as_a_scientist_reads_them(tmp_path):
    """Two runs of one config: the index names each by its folder; the Markdown
    tables parse (a '|' in a header once split it); an animation made earlier
    stays in a later report; the energy drift says what it counts and what this
    scene's walls take."""
    from sphrun.report import METRIC_COLUMNS

    data = scene(2, physics={"gravity": [0.0, -9.81]}, time__end=0.01, output__frames=3,
                 boundaries=[{"kind": "box", "lo": [-0.5, -0.5], "hi": [1.5, 1.5],
                              "response": {"restitution": 0.5, "friction": 0.1}}])
    for name in ("first", "second"):
        sphrun.run(cfg_of(data), tmp_path / "runs" / name)
    report_run(tmp_path / "runs" / "first", animate=True)
    reports = [report_run(tmp_path / "runs" / n) for n in ("first", "second")]
    index_md = write_index(reports, tmp_path / "runs")[0].read_text()
    assert _tables(index_md) == [len(METRIC_COLUMNS)]
    rows = [line for line in index_md.splitlines() if line.startswith("| first") or line.startswith("| second")]
    assert len(rows) == 2  # by folder, not twice "test"
    md = (tmp_path / "runs" / "first" / "report.md").read_text()
    assert _tables(md) == [len(METRIC_COLUMNS)]
    assert "![animation](animation.gif)" in md  # the earlier --animate is not dropped
    assert "![animation]" not in (tmp_path / "runs" / "second" / "report.md").read_text()
    assert "E = kinetic + elastic (Tait) energy + potential" in md
    assert "its box walls (restitution 0.5, friction 0.1) take kinetic energy at each bounce" in md


def test_report_index_folder_is_made_or_refused_before_rendering(tmp_path):
    import subprocess
    import sys

    sphrun.run(cfg_of(scene(2, time__end=0.01, output__frames=2)), tmp_path / "r")
    cmd = [sys.executable, "-m", "sphrun.cli", "report", str(tmp_path / "r")]
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = subprocess.run(cmd + ["--index", str(blocker / "idx")], capture_output=True, text=True, timeout=600)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert f"--index {blocker / 'idx'}: cannot create the folder" in p.stderr
    assert not (tmp_path / "r" / "report.md").exists()  # refused before any report was written
    p = subprocess.run(cmd + ["--index", str(tmp_path / "new" / "idx")], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "new" / "idx" / "index.md").exists() and (tmp_path / "r" / "report.html").exists()


def test_side_view_cuts_the_walls_at_the_mid_plane():
    """A funnel panel (a slanted quad from the rim z = 1 down to the opening z = 0.6)
    cut by y = 0.5 is one slanted segment, not a closed trapezoid; a panel on the
    far side of the plane gives nothing."""
    import numpy as np

    from sphrun.report import _section

    panel = np.array([[0.1, 0.1, 1.0], [0.1, 0.9, 1.0], [0.4, 0.6, 0.6], [0.4, 0.4, 0.6]])
    seg = _section(panel, 1, 0.5)
    assert seg.shape == (2, 3)
    assert np.allclose(sorted(map(tuple, seg)), [(0.1, 0.5, 1.0), (0.4, 0.5, 0.6)])
    assert _section(panel + [0, 1.0, 0], 1, 0.5) is None


def test_snapshots_colour_by_the_field_asked_for(tmp_path):
    """--colour pressure | density: the colour bar spans the fluid's 1st to 99th
    percentile of that field; an unknown field is a one-line error."""
    import subprocess
    import sys

    import numpy as np

    from sphrun.report import colour_values

    data = scene(2, physics={"gravity": [0.0, -9.81]}, time__end=0.01, output__frames=2)
    sphrun.run(cfg_of(data), tmp_path / "r")
    tr = sphrun.load(tmp_path / "r")
    for k in range(len(tr.time)):
        assert np.array_equal(colour_values(tr, "density", k), tr.density[k])
        assert np.array_equal(colour_values(tr, "density", k, 3), tr.density[k][::3])
        assert np.allclose(colour_values(tr, "speed", k), np.linalg.norm(tr.velocity[k], axis=1))
    cmd = [sys.executable, "-m", "sphrun.cli", "report", str(tmp_path / "r"), "--colour"]
    p = subprocess.run(cmd + ["density"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    p = subprocess.run(cmd + ["vorticity"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 2 and "--colour vorticity: unknown (valid: speed, pressure, density)" in p.stderr
    assert "Traceback" not in p.stderr


def test_a_large_run_is_drawn_thinned_and_measured_whole(tmp_path, monkeypatch):
    """Above MAX_PLOT_POINTS particles the figures draw every k-th particle (boundary
    particles among them still grey) and say so, while the metrics count every
    particle of every frame: escaped particles and a NaN in one frame are seen
    whatever the stride skips."""
    import h5py
    import numpy as np

    import sphrun.report as R
    from conftest import funnel_scene

    data = funnel_scene(frames=3)
    data["boundaries"].append({"kind": "box", "lo": [-0.5, -0.5], "hi": [1.5, 2.0]})
    sphrun.run(cfg_of(data), tmp_path / "r")
    tr = sphrun.load(tmp_path / "r")
    n, fluid = tr.n, tr.fluid
    assert 0 < fluid < n
    with h5py.File(tmp_path / "r" / "trajectory.h5", "r+") as f:
        pos = f["particles/fluid/position/value"]
        pos[-1, 1] = [5.0, 5.0]          # one particle out of the box in the last frame, not a multiple of 3
        f["particles/fluid/density/value"][1, 4] = np.nan
    monkeypatch.setattr(R, "MAX_PLOT_POINTS", -(-n // 3))
    assert R.plot_stride(n) == 3
    values = R.colour_values(tr, "density", 0, 3)
    colours = R._colours(tr, values, 3)
    picked = np.arange(0, n, 3)
    assert np.array_equal(np.isnan(colours), picked >= fluid)
    scan = R.scan_frames(tr, tr.scene())
    assert not scan.finite and list(scan.inside) == [n, n, n, n - 1]
    assert list(R.inside_counts(tr, tr.scene())) == list(scan.inside)
    rep = report_run(tmp_path / "r")
    assert rep.metrics.escaped == 1 and not rep.metrics.finite and not rep.metrics.stable
    captured = []
    monkeypatch.setattr(R.plt.Figure, "suptitle", lambda self, t, **k: captured.append(t))
    R.snapshot_figure(tr, tr.scene(), tmp_path / "s.png")
    assert f"1 in 3 of {n:,} particles drawn" in captured[-1]
