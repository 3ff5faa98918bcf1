"""`sphrun bench` measures what it says: the steps it times are taken in one
engine call each, a refused step is an error, and the rebuild share it reports
is the engine's."""

import pytest

from sphrun import bench as B
from sphrun.config import parse_config
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation


def test_the_moving_block_rebuilds_its_list_and_the_block_at_rest_does_not():
    still = B.block(2, 400, 40, repeats=1)
    moving = B.block(2, 400, 40, repeats=1, moving=True)
    assert still.steps == moving.steps == 40
    assert still.list_rebuilds == 0.0
    # sheared at 4.5 m/s at the top over dt ~ 0.25 h / c0: a rebuild every few steps
    assert 0.05 < moving.list_rebuilds < 0.6
    assert 10 < moving.neighbours < 40 and moving.us_per_particle_step > 0


def test_a_step_the_engine_refuses_is_an_error_not_a_faster_benchmark():
    scene = B.block_scene(2, 400)
    scene["time"]["end"] = 1e9  # dt below 1e-12 of the end time: the engine stops after each step
    cfg = parse_config(scene)
    with pytest.raises(RuntimeError, match=r"benchmark block: 1 of 5 steps, then time step too small"):
        B.measure(Simulation(cfg, build_particles(cfg)), "block", 40, repeats=1)


def test_term_costs_measure_the_scene_with_each_optional_term_off_alone(tmp_path):
    """`sphrun bench --terms`: the scene's cost, and each optional term it has
    switched off alone (artificial viscosity, gravity here; nothing else), with
    the difference as the term's cost, in the table and in terms.csv."""
    import csv
    import subprocess
    import sys

    from conftest import scene, write_yaml

    path = write_yaml(tmp_path / "s.yaml", scene(2, physics={"gravity": [0.0, -9.81]}))
    ref, costs = B.term_costs(parse_config(scene(2, physics={"gravity": [0.0, -9.81]})), steps=20, repeats=1)
    assert [c.term for c in costs] == ["artificial viscosity", "gravity"]
    assert [c.key for c in costs] == ["physics.artificial_viscosity", "physics.gravity"]
    for c in costs:
        assert c.with_term > 0 and c.without > 0
        assert c.cost == pytest.approx(c.with_term - c.without)
    csv_path = tmp_path / "out" / "terms.csv"
    p = subprocess.run([sys.executable, "-m", "sphrun.cli", "bench", "--terms", str(path), "--set",
                        "physics.gravity=null", "--csv", str(csv_path)], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "artificial viscosity" in p.stdout and "(the whole scene)" in p.stdout
    rows = list(csv.DictReader(csv_path.open()))
    assert [r["term"] for r in rows] == ["artificial viscosity"]  # gravity was set off: not a term of the scene
    assert float(rows[0]["us_with"]) > 0 and float(rows[0]["us_without"]) > 0
    p = subprocess.run([sys.executable, "-m", "sphrun.cli", "bench", "--terms", str(path), "--scaling"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--terms: measures one scene's terms; not with --busy or --scaling" in p.stderr
