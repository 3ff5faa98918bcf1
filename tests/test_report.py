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
        assert html.count("data:image/png;base64,") == 2  # self-contained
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
