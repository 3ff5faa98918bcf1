"""Sweeps: expansion and validation, the results table, failures as rows, resume,
dask against serial, and the Pareto / convergence / tolerance analysis of reports.

The metrics below are referenced by sweep files as ``test_sweep:NAME``: pytest
puts tests/ on sys.path (conftest is imported the same way), and dask's worker
processes inherit it."""

import csv
import json
import math

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import sphrun
from sphrun import sweep as S
from sphrun import sweep_report as R
from sphrun.cli import app
from sphrun.errors import ConfigError

from conftest import ROOT, scene, write_yaml

#: one engine variant for every run here (a Tait block at rest, no gravity), so one compile
BASE = dict(particles__spacing=0.2, particles__blocks__0__perturb={"pressure": 0.02}, time__end=0.02,
            output__frames=1)


def final_kinetic_energy(run_dir):
    return float(sphrun.load(run_dir).observables["kinetic_energy"][-1])


def kinetic_energy_or_raise(run_dir):
    tr = sphrun.load(run_dir)
    if tr.n < 10:
        raise ValueError(f"too few particles for this metric ({tr.n})")
    return float(tr.observables["kinetic_energy"][-1])


def interrupt_at_coarse(run_dir):
    if sphrun.load(run_dir).n < 10:
        raise KeyboardInterrupt
    return 0.0


def make_sweep(tmp_path, name="sw", **spec):
    write_yaml(tmp_path / "base.yaml", scene(2, **BASE))
    data = {"name": name, "base": "base.yaml", **spec}
    return write_yaml(tmp_path / f"{name}.yaml", data)


def table(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def inputs_only(rows):
    """The columns that must not depend on where or when a run ran."""
    return [{k: v for k, v in r.items() if k not in S.TIMING_COLUMNS} for r in rows]


# ----------------------------------------------------------------------------- expansion
def test_grid_points_and_repeat_expand_with_stable_unique_slugs(tmp_path):
    sw = S.load_sweep(make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1, 0.05], "kernel.hdx": [1.3, 2.0]},
                                 repeat=2))
    assert len(sw.runs) == 3 * 2 * 2 and sw.keys == ["particles.spacing", "kernel.hdx"]
    assert len({r.folder for r in sw.runs}) == 12 and len({r.slug for r in sw.runs}) == 6
    assert sw.runs[0].folder == "particles.spacing=0.2,kernel.hdx=1.3/rep0"
    assert sw.runs[1].folder == "particles.spacing=0.2,kernel.hdx=1.3/rep1"
    assert [r.folder for r in S.load_sweep(tmp_path / "sw.yaml").runs] == [r.folder for r in sw.runs]
    assert sw.runs[0].config["particles"]["spacing"] == 0.2 and sw.runs[-1].config["kernel"]["hdx"] == 2.0
    assert [r.particles for r in sw.runs[::4]] == [25, 100, 400]

    pts = S.load_sweep(make_sweep(tmp_path, "p", points=[{"time.cfl": 0.1}, {"time.cfl": 0.2, "kernel.hdx": 1.5},
                                                          {"time.cfl": 0.3}], set={"output.frames": 3}))
    assert len(pts.runs) == 3 and pts.keys == ["time.cfl", "kernel.hdx"]
    assert len({r.slug for r in pts.runs}) == 3
    from sphrun.sweep.points import point_slugs

    slugs = point_slugs([{"time.cfl": 0.1}, {"time.cfl": "0.1"}])
    assert len(set(slugs)) == 2  # 0.1 and "0.1" print alike: a digest tells them apart
    with pytest.raises(ConfigError, match=r"points\.1\.time\.cfl: .*must be a valid number, got '0\.1'"):
        S.load_sweep(make_sweep(tmp_path, "q", points=[{"time.cfl": 0.1}, {"time.cfl": "0.1"}]))  # not coerced
    assert pts.runs[1].config["output"]["frames"] == 3
    assert all(r.slug.replace(",", "").replace("=", "").replace(".", "").replace("-", "").replace("_", "").isalnum()
               for r in pts.runs)


@pytest.mark.parametrize("spec, where", [
    ({"grid": {"time.cfll": [0.1]}}, "grid.time.cfll"),
    ({"grid": {"time.cfl": [0.1, -1.0]}}, "grid.time.cfl"),
    ({"points": [{"time.cfl": 0.1}, {"kernel.hdx": "wide"}]}, "points.1.kernel.hdx"),
    ({"grid": {"time.cfl": [0.1]}, "set": {"output.frames": 0}}, "set.output.frames"),
    ({"grid": {"time.cfl": [0.1]}, "repeats": 2}, "repeats"),
    ({"grid": {"time.cfl": [0.1]}, "repeat": 0}, "repeat"),
    ({"grid": {"time.cfl": [0.1]}, "points": [{"time.cfl": 0.2}]}, "grid"),
    ({"grid": {"time.cfl": []}}, "grid.time.cfl"),
    ({"grid": {"time.cfl": [0.1, 0.1]}}, "grid.time.cfl"),
    ({"grid": {"time cfl": [0.1]}}, "grid.time cfl"),
])
def test_bad_key_or_value_is_one_line_naming_the_sweep_key(tmp_path, spec, where):
    with pytest.raises(ConfigError) as e:
        S.load_sweep(make_sweep(tmp_path, **spec))
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(tmp_path / "sw.yaml"))
    assert e.value.path == where, msg
    if "-1" in str(spec):
        assert "point time.cfl=-1.0: time.cfl: must be >" in msg


def test_bad_metric_is_caught_before_anything_runs(tmp_path):
    sw = S.load_sweep(make_sweep(tmp_path, grid={"time.cfl": [0.1]}, metric="test_sweep:no_such_function"))
    with pytest.raises(ConfigError, match="metric"):
        S.run_sweep(sw, tmp_path / "res", serial=True)
    assert not (tmp_path / "res").exists()


@pytest.mark.parametrize("name", ["sod_resolution_cfl", "cost_scaling", "dam_break", "gresho_options",
                                  "dam_break_pressure"])
def test_shipped_sweeps_expand_and_validate(name):
    sw = S.load_sweep(ROOT / "configs" / "sweeps" / f"{name}.yaml")
    assert sw.runs and len({r.folder for r in sw.runs}) == len(sw.runs)
    if name == "sod_resolution_cfl":
        assert len(sw.runs) == 9 and sw.metric == "sod"
        S.check_metric(sw)
    elif name == "dam_break":
        assert len(sw.runs) == 12 and sw.metric == "dam_break"
        S.check_metric(sw)
    elif name == "dam_break_pressure":  # ranked by the distance to the converged peer, a function metric
        assert len(sw.runs) == 8 and sw.metric == "sphrun.validation:dam_pressure_peer"
        assert {r.particles for r in sw.runs} == {2324, 9296}
        S.check_metric(sw)
    elif name == "gresho_options":
        assert len(sw.runs) == 12 and sw.metric == "gresho"
        assert {r.particles for r in sw.runs} == {2500, 10000}
        S.check_metric(sw)
    else:
        n = {d: sorted(r.particles for r in sw.runs if r.dimension == d) for d in (2, 3)}
        assert n[2][0] <= 200 and n[2][-1] >= 900_000 and n[3][0] <= 200 and n[3][-1] >= 90_000
        assert sw.spec.max_steps and sw.spec.max_steps <= 50


# ----------------------------------------------------------------------------- running
def test_serial_sweep_writes_one_row_per_run(tmp_path):
    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1], "kernel.hdx": [1.3, 2.0]},
                      metric="test_sweep:final_kinetic_energy")
    res = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path / "res"), "--serial", "-q"])
    assert res.exit_code == 0, res.output
    assert "completed" in res.output and "spacing=0.1, hdx=2.0" in res.output
    folder = tmp_path / "res" / "sw"
    rows = table(folder / "sweep.csv")
    assert list(rows[0]) == ["particles.spacing", "kernel.hdx", *S.COLUMNS]
    assert [(r["particles.spacing"], r["kernel.hdx"]) for r in rows] == [("0.2", "1.3"), ("0.2", "2.0"),
                                                                        ("0.1", "1.3"), ("0.1", "2.0")]
    assert [r["particles"] for r in rows] == ["25", "25", "100", "100"]
    for r in rows:
        assert r["status"] == "completed" and r["reason"] == "" and int(r["steps"]) > 0
        assert float(r["wall_time"]) > 0 and float(r["particle_steps_per_second"]) > 0
        assert float(r["peak_rss_mib"]) >= 0 and r["dimension"] == "2"
        run_dir = folder / r["run_dir"]
        assert (run_dir / "trajectory.h5").exists()
        assert yaml.safe_load((run_dir / "config.yaml").read_text())["kernel"]["hdx"] == float(r["kernel.hdx"])
        assert float(r["error"]) == pytest.approx(final_kinetic_energy(run_dir), rel=1e-12)
        assert json.loads((run_dir / "row.json").read_text())["status"] == "completed"
    assert len({r["error"] for r in rows}) == 4  # the metric sees each run's own trajectory
    assert json.loads((folder / "sweep.json").read_text())["keys"] == ["particles.spacing", "kernel.hdx"]


def test_unstable_and_failed_points_are_rows_and_the_sweep_goes_on(tmp_path):
    sw = S.load_sweep(make_sweep(tmp_path, points=[
        {"particles.spacing": 0.1},
        {"particles.spacing": 0.1, "time.dt": 0.02},        # 5 m/s, dt 0.02 s over dx 0.1 m: CFL 1 exceeded
        {"particles.spacing": 0.5},                          # the metric raises on this one
        {"particles.spacing": 0.2},
    ], set={"particles.blocks.0.velocity": [6.0, 0.0], "time.end": 0.04}, metric="test_sweep:kinetic_energy_or_raise"))
    out = S.run_sweep(sw, tmp_path / "res", serial=True)
    rows = table(out.csv)
    assert [r["status"] for r in rows] == ["completed", "unstable", "failed", "completed"]
    assert "CFL" in rows[1]["reason"] and math.isnan(float(rows[1]["error"]))
    assert rows[2]["reason"] == "metric test_sweep:kinetic_energy_or_raise: ValueError: too few particles for " \
                                "this metric (4)"
    assert math.isfinite(float(rows[3]["error"])) and out.exit_code == 1


def test_a_restarted_sweep_runs_only_what_is_missing(tmp_path):
    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1]}, repeat=2,
                      metric="test_sweep:final_kinetic_energy")
    folder = tmp_path / "res" / "sw"
    S.run_sweep(S.load_sweep(path), tmp_path / "res", serial=True)
    first = table(folder / "sweep.csv")
    h5 = [folder / r["run_dir"] / "trajectory.h5" for r in first]
    stamps = [p.stat().st_mtime_ns for p in h5]
    (folder / first[2]["run_dir"] / "row.json").unlink()  # as if killed before this run finished

    out = S.run_sweep(S.load_sweep(path), tmp_path / "res", serial=True)
    assert out.reused == 3
    again = [p.stat().st_mtime_ns for p in h5]
    assert [a != b for a, b in zip(stamps, again)] == [False, False, True, False]
    second = table(folder / "sweep.csv")
    assert second[:2] + second[3:] == first[:2] + first[3:]  # reused rows, byte for byte
    assert inputs_only(second) == inputs_only(first)

    # a changed setting makes every row stale; --rerun forces all
    spec = yaml.safe_load(path.read_text())
    spec["set"] = {"time.end": 0.01}
    write_yaml(path, spec)
    assert S.run_sweep(S.load_sweep(path), tmp_path / "res", serial=True).reused == 0
    assert S.run_sweep(S.load_sweep(path), tmp_path / "res", serial=True, rerun=True).reused == 0


def test_ctrl_c_keeps_the_table_and_marks_the_rest_interrupted(tmp_path):
    path = make_sweep(tmp_path, points=[{"particles.spacing": 0.2}, {"particles.spacing": 0.5},
                                        {"particles.spacing": 0.25}], metric="test_sweep:interrupt_at_coarse")
    res = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path / "res"), "--serial", "-q"])
    assert res.exit_code == 130, res.output
    rows = table(tmp_path / "res" / "sw" / "sweep.csv")
    assert [r["status"] for r in rows] == ["completed", "interrupted", "interrupted"]
    assert not (tmp_path / "res" / "sw" / rows[1]["run_dir"] / "row.json").exists()  # reruns next time


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_table(tmp_path):
    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1], "kernel.hdx": [1.3, 2.0]},
                      metric="test_sweep:final_kinetic_energy")
    serial = S.run_sweep(S.load_sweep(path), tmp_path / "serial", serial=True)
    dask = S.run_sweep(S.load_sweep(path), tmp_path / "dask", workers=2)
    assert dask.workers.startswith("LocalCluster, 2 worker processes")
    a, b = table(serial.csv), table(dask.csv)
    assert inputs_only(a) == inputs_only(b) and all(r["status"] == "completed" for r in b)
    assert len({r["host"] for r in b}) == 2 and {r["host"] for r in a} != {r["host"] for r in b}


# ------------------------------------------------------------- signals, lost workers, bad tables
def _sweep_process(tmp_path, path, *extra):
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-m", "sphrun.cli", "sweep", str(path), "--results",
                             str(tmp_path / "res"), "-q", *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _rows_when(csv_path, ready, timeout=120.0):
    import time

    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            rows = table(csv_path)
            if ready(rows):
                return rows
        except OSError:
            pass
        time.sleep(0.002)
    raise TimeoutError(csv_path)


@pytest.mark.slow
def test_a_ctrl_c_while_the_workers_run_leaves_nothing_for_the_resource_tracker(tmp_path):
    """A Ctrl-C while both workers are in the middle of a run: the cluster kills
    them, and stderr stays clean.  numba's threading layer used to take a named
    semaphore in each worker (a multiprocessing lock), which a killed worker never
    released: multiprocessing's resource tracker then warned of 'leaked semaphore
    objects' on the sweep's stderr."""
    import signal
    import time

    path = make_sweep(tmp_path, grid={"kernel.hdx": [1.3, 2.0]}, set={"time.end": 100.0, "particles.spacing": 0.025})
    proc = _sweep_process(tmp_path, path, "--workers", "2")
    try:
        deadline = time.time() + 120
        while len(list((tmp_path / "res" / "sw").glob("*/*/trajectory.h5"))) < 2 and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)   # both runs stepping
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130 and "Traceback" not in err, (proc.returncode, err)
    assert "leaked semaphore" not in err, err
    assert [r["status"] for r in table(tmp_path / "res" / "sw" / "sweep.csv")] == ["interrupted"] * 2


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", 130)])
@pytest.mark.parametrize("when", ["as the table is first written", "while the cluster starts",
                                  "after the first row"])
def test_a_signal_at_any_moment_of_a_dask_sweep_stops_it_with_the_rest_interrupted(tmp_path, sig, code, when):
    """A batch scheduler's cancel (SIGTERM) or Ctrl-C (SIGINT), at start-up or while
    results arrive: exit 143 / 130 at once, every row finished or ``interrupted``,
    never ``failed`` or ``pending``; the interrupted runs rerun next time."""
    import signal
    import time

    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1, 0.05], "kernel.hdx": [1.3, 2.0]},
                      set={"time.end": 0.2})
    proc = _sweep_process(tmp_path, path, "--workers", "2")
    csv_path = tmp_path / "res" / "sw" / "sweep.csv"
    try:
        if when == "after the first row":
            _rows_when(csv_path, lambda rows: any(r["status"] == "completed" for r in rows))
        else:
            _rows_when(csv_path, lambda rows: len(rows) == 6)
            if when == "while the cluster starts":
                time.sleep(0.3)
        proc.send_signal(getattr(signal, sig))
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == code and "Traceback" not in err, (proc.returncode, err)
    assert "leaked semaphore" not in err, err   # the workers the cluster killed left nothing to clean up
    rows = table(csv_path)
    assert {r["status"] for r in rows} <= {"completed", "interrupted"} and \
        any(r["status"] == "interrupted" for r in rows), [r["status"] for r in rows]
    for r in rows:
        assert (tmp_path / "res" / "sw" / r["run_dir"] / "row.json").exists() == (r["status"] == "completed")


def _kill_workers_as_they_start(proc, count, seconds=60.0):
    """SIGKILL the first ``count`` dask worker processes of ``proc`` (the children of
    its fork server) as soon as they appear; returns how many were killed."""
    import time

    import psutil

    me, killed, deadline = psutil.Process(proc.pid), set(), time.time() + seconds
    while proc.poll() is None and len(killed) < count and time.time() < deadline:
        try:
            for c in me.children(recursive=True):
                parent = c.parent()
                if c.pid not in killed and parent is not None and parent.pid != proc.pid \
                        and "forkserver" in " ".join(parent.cmdline()):
                    c.kill()
                    killed.add(c.pid)
                    if len(killed) == count:
                        break
        except psutil.Error:
            pass
        time.sleep(0.001)
    return len(killed)


@pytest.mark.slow
def test_a_worker_killed_as_it_starts_is_replaced_and_the_sweep_ends(tmp_path):
    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1]})
    proc = _sweep_process(tmp_path, path, "--workers", "2")
    try:
        assert _kill_workers_as_they_start(proc, 1) == 1, proc.communicate()
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0 and "Traceback" not in err, err
    assert [r["status"] for r in table(tmp_path / "res" / "sw" / "sweep.csv")] == ["completed", "completed"]


@pytest.mark.slow
def test_workers_that_never_start_are_one_line_and_the_table_stays(tmp_path):
    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1]})
    proc = _sweep_process(tmp_path, path, "--workers", "2")
    try:
        _kill_workers_as_they_start(proc, 100, seconds=120)
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    lines = [line for line in err.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "did not start twice" in lines[0], err
    assert [r["status"] for r in table(tmp_path / "res" / "sw" / "sweep.csv")] == ["pending", "pending"]


@pytest.mark.slow
def test_a_second_sweep_into_a_folder_in_use_is_refused(tmp_path):
    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1, 0.05]}, set={"time.end": 0.5})
    first = _sweep_process(tmp_path, path, "--serial")
    try:
        _rows_when(tmp_path / "res" / "sw" / "sweep.csv", lambda rows: len(rows) == 3)
        res = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path / "res"), "--serial", "-q"])
        assert first.poll() is None, "the first sweep ended before the second started: make it longer"
        lines = [line for line in res.output.splitlines() if line.strip()]
        assert res.exit_code == 2 and len(lines) == 1, res.output
        assert f"in use by another sphrun sweep (pid {first.pid})" in lines[0]
        _, err = first.communicate(timeout=300)
    finally:
        first.kill()
    assert first.returncode == 0, err
    assert [r["status"] for r in table(tmp_path / "res" / "sw" / "sweep.csv")] == ["completed"] * 3


def _write_rows(path, header, rows):
    path.write_text("\n".join([header, *rows]) + "\n")


def test_bad_rows_in_sweep_csv_are_reported_not_raised(tmp_path):
    path = make_sweep(tmp_path, grid={"particles.spacing": [0.2, 0.1]}, metric="test_sweep:final_kinetic_energy")
    out = S.run_sweep(S.load_sweep(path), tmp_path / "res", serial=True)
    header, *good = out.csv.read_text().splitlines()
    bad = [good[0].replace(",0,0,completed,", ",zero,0,completed,", 1),        # point not a number
           good[0].replace(",completed,", ",finished,", 1),                  # unknown status
           "0.3,2",                                                           # cells missing
           good[1] + ",extra,cells"]                                          # too many cells
    _write_rows(out.csv, header, [*good, *bad])
    res = CliRunner().invoke(app, ["report", str(out.folder)])
    assert res.exit_code == 0 and res.exception is None, res.output
    text = " ".join(res.output.split())
    assert "4 row(s) of sweep.csv left out: line 4: point 'zero' is not a whole number; line 5: status " \
           "'finished' is not one of" in text and "line 6: missing" in text and "line 7: more cells" in text
    assert "2 points" in text  # the good rows still make the report
    _write_rows(out.csv, header, bad)
    res = CliRunner().invoke(app, ["report", str(out.folder)])
    assert res.exit_code == 2 and "no row of the sweep table can be read (line 2: point 'zero'" in res.output
    out.csv.write_bytes(b"\xff\xfe" + header.encode())
    res = CliRunner().invoke(app, ["report", str(out.folder)])
    assert res.exit_code == 2 and "cannot read the sweep table" in res.output and res.exception is not None \
        and isinstance(res.exception, SystemExit)


# ----------------------------------------------------------------------------- analysis
def test_pareto_front_keeps_only_non_dominated_points():
    cost = [1, 2, 3, 4, 2, 5, np.nan, 1]
    err = [10, 5, 5, 1, 6, 1, 0.1, 10]
    # (1,10) twice: neither dominates the other; (3,5) loses to (2,5); (2,6) to (2,5); (5,1) to (4,1); NaN never
    assert R.pareto_front(cost, err).tolist() == [True, True, False, True, False, False, False, True]


def test_convergence_order_recovers_a_known_slope():
    h = np.array([0.04, 0.02, 0.01, 0.005])
    slope, intercept = R.convergence_order(h, 3.0 * h ** 1.5)
    assert slope == pytest.approx(1.5, abs=1e-12) and intercept == pytest.approx(math.log(3.0))
    noisy = 0.5 * h ** 2 * np.array([1.05, 0.95, 1.04, 0.97])
    assert R.convergence_order(h, noisy)[0] == pytest.approx(2.0, abs=0.1)
    with pytest.raises(ValueError):
        R.convergence_order([0.1, 0.1], [1.0, 2.0])


def _synthetic(folder, rows, keys=("particles.spacing", "time.cfl"), metric="m:f"):
    folder.mkdir(parents=True)
    full = []
    for i, (vals, wall, err, status) in enumerate(rows):
        full.append({"values": dict(zip(keys, vals)), "point": i, "rep": 0, "status": status, "reason": "",
                     "error": err, "tolerance": math.nan, "passed": None, "particles": int(round(0.1 / vals[0])),
                     "dimension": 1, "steps": 100, "sim_time": 0.2, "max_cfl": 0.1, "energy_drift": 0.0,
                     "wall_time": wall, "compile_time": 0.0, "particle_steps_per_second": 1e7 / wall * vals[0],
                     "peak_rss_mib": 1.0, "host": "h", "run_dir": f"p{i}/rep0"})
    S.write_csv(folder / "sweep.csv", list(keys), full)
    (folder / "sweep.json").write_text(json.dumps({"name": folder.name, "metric": metric}))
    return full


def test_report_from_a_synthetic_table(tmp_path):
    pts = []
    for cfl, k in ((0.1, 2.0), (0.5, 4.0)):
        for h in (0.004, 0.002, 0.001):
            pts.append(((h, cfl), 1e-3 / h / cfl, k * h ** 2, "completed"))  # error ~ h^2, cost ~ 1/(h cfl)
    pts.append(((0.0005, 0.5), 9.0, math.nan, "unstable"))
    _synthetic(tmp_path / "sw", pts)
    rep = R.report_sweep(tmp_path / "sw", tolerance=1e-5)
    assert {p.name for p in rep.files} == {"sweep_error_wall.png", "sweep_convergence.png", "sweep_cost.png",
                                           "sweep.md", "sweep.html"}
    assert all(p.stat().st_size > 1000 for p in rep.files)
    assert sorted(f.order for f in rep.fits) == pytest.approx([2.0, 2.0])
    assert {f.group for f in rep.fits} == {"cfl=0.1", "cfl=0.5"}
    # h=0.002, cfl=0.5: error 1.6e-5 > 1e-5; h=0.002, cfl=0.1: 8e-6 at wall 5 s; h=0.001, cfl=0.5: 4e-6 at 2 s
    assert rep.cheapest.label == "spacing=0.001, cfl=0.5" and rep.cheapest.wall_time == pytest.approx(2.0)
    assert [p.label for p in rep.pareto] == ["spacing=0.004, cfl=0.5", "spacing=0.002, cfl=0.5",
                                             "spacing=0.001, cfl=0.5", "spacing=0.001, cfl=0.1"]
    md = (tmp_path / "sw" / "sweep.md").read_text()
    assert "Cheapest setting with error <= 1e-05: spacing=0.001, cfl=0.5" in md and "Pareto set" in md
    assert "| spacing=0.0005, cfl=0.5 | 1 | unstable |" in md
    assert "data:image/png;base64," in (tmp_path / "sw" / "sweep.html").read_text()
    assert R.report_sweep(tmp_path / "sw", tolerance=1e-7).cheapest is None
    assert "No setting meets error <= 1e-07." in (tmp_path / "sw" / "sweep.md").read_text()


def test_report_without_a_metric_skips_error_figures_with_a_note(tmp_path):
    _synthetic(tmp_path / "c", [((0.01, 0.25), 1.0, math.nan, "completed"), ((0.005, 0.25), 3.0, math.nan,
                                                                              "completed")], metric=None)
    res = CliRunner().invoke(app, ["report", str(tmp_path / "c"), "--tolerance", "0.1"])
    assert res.exit_code == 0, res.output
    assert "No setting meets" in res.output and "no metric" in res.output
    assert (tmp_path / "c" / "sweep_cost.png").exists() and not (tmp_path / "c" / "sweep_error_wall.png").exists()
    assert "Error figures skipped: this sweep has no metric." in (tmp_path / "c" / "sweep.md").read_text()


def test_report_ranks_runs_without_the_engine_compile(tmp_path):
    """The first run of an engine variant pays its compile, later ones load it from the
    cache: a run's cost in the report is its wall time less the compile it reported, so
    the Pareto front compares methods, not which run happened to compile first."""
    full = _synthetic(tmp_path / "sw", [((0.002, 0.1), 30.0, 1e-4, "completed"),
                                        ((0.001, 0.1), 3.0, 5e-5, "completed")])
    full[0]["compile_time"] = 29.0  # the first run compiled: 1 s of stepping
    S.write_csv(tmp_path / "sw" / "sweep.csv", ["particles.spacing", "time.cfl"], full)
    rep = R.report_sweep(tmp_path / "sw")
    assert [p.wall_time for p in rep.points] == pytest.approx([1.0, 3.0])
    assert [p.label for p in rep.pareto] == ["spacing=0.002, cfl=0.1", "spacing=0.001, cfl=0.1"]
