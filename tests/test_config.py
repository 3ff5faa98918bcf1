"""Scene schema: one clear line naming the file and key for every kind of bad input."""

import subprocess
import sys

import pytest

from sphrun.config import load_config
from sphrun.errors import ConfigError

from conftest import scene, write_yaml


def _err(data, tmp_path):
    """The error of the whole front end: schema, geometry and initial particles."""
    from sphrun.scenes import build_particles

    path = write_yaml(tmp_path / "x.yaml", data)
    with pytest.raises(ConfigError) as exc:
        build_particles(load_config(path), str(path))
    return str(exc.value)


@pytest.mark.parametrize("override, key, words", [
    ({"material__eos__gamma": 0.5}, "material.eos.gamma", "must be >= 1"),
    ({"particles__spacing": -0.1}, "particles.spacing", "must be > 0"),
    ({"particles__spacing": 0}, "particles.spacing", "must be > 0"),
    ({"dimension": 4}, "dimension", "1, 2 or 3"),
    ({"domain__lo": [0.0]}, "domain.lo", "must have 2 components"),
    ({"domain__hi": [-2.0, 5.0]}, "domain.hi", "must exceed lo"),
    ({"time__end": "soon"}, "time.end", "valid number"),
    ({"time__end": float("nan")}, "time.end", "nan"),
    ({"material__eos__kind": "water"}, "material.eos", "tait"),
    ({"physics__gravity": [0, 0, -9.81]}, "physics.gravity", "2 components"),
    ({"physics__buoyancy": {"beta": 0.1}}, "physics.buoyancy", "needs physics.gravity"),
    ({"boundaries": [{"kind": "plane", "point": [0, 0], "normal": [0, 0]}]}, "boundaries.0.normal", "non-zero"),
    ({"boundaries": [{"kind": "polygon", "vertices": [[0, 0], [1, 1], [2, 2]]}]}, "boundaries.0.vertices",
     "degenerate"),
    ({"boundaries": [{"kind": "wall", "vertices": [[0, 0], [0, 0]]}]}, "boundaries.0.vertices", "degenerate"),
    ({"particles__blocks__0__kind": "cloud"}, "particles.blocks.0", "lattice"),
    ({"particles__blocks__0__lo": [-5.0, 0.0]}, "particles.blocks.0", "outside the domain"),
    ({"particles__blocks__0": {"kind": "points", "positions": [[0.5, 0.5], [9.0, 0.0]]}}, "particles.blocks.0",
     "outside the domain"),
])
def test_bad_values_name_the_key(tmp_path, override, key, words):
    msg = _err(scene(2, **override), tmp_path)
    assert msg.startswith(str(tmp_path / "x.yaml") + ": " + key), msg
    assert words in msg
    assert "\n" not in msg


def test_unknown_key_lists_the_valid_ones(tmp_path):
    msg = _err(scene(2, material__eos__stiffness=3), tmp_path)
    assert "material.eos.stiffness: unknown key" in msg
    assert "c0" in msg and "gamma" in msg


def test_unprintable_key_stays_on_one_line(tmp_path):
    msg = _err(scene(2, **{"\x1e": 1}), tmp_path)
    assert "'\\x1e': unknown key" in msg and len(msg.splitlines()) == 1


def test_unknown_top_level_key(tmp_path):
    msg = _err(scene(2, solver="wcsph"), tmp_path)
    assert "solver: unknown key" in msg and "particles" in msg


def test_ideal_gas_needs_energy_equation(tmp_path):
    msg = _err(scene(1, material__eos={"kind": "ideal_gas", "gamma": 1.4}), tmp_path)
    assert "physics.energy_equation: must be true" in msg


def test_not_yaml_missing_empty(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("dimension: [2\n  domain: {")
    with pytest.raises(ConfigError, match="not valid YAML: line"):
        load_config(bad)
    with pytest.raises(ConfigError, match="file not found"):
        load_config(tmp_path / "nope.yaml")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="empty"):
        load_config(empty)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_config(lst)


def test_defaults_are_filled_and_name_comes_from_file(tmp_path):
    path = write_yaml(tmp_path / "mine.yaml", {k: v for k, v in scene(2).items() if k != "name"})
    cfg = load_config(path)
    assert cfg.name == "mine"
    assert cfg.kernel.hdx == 1.3
    assert cfg.physics.artificial_viscosity.alpha == 1.0
    assert cfg.physics.density == "continuity"


def test_overrides_by_dotted_key(tmp_path):
    path = write_yaml(tmp_path / "s.yaml", scene(2))
    cfg = load_config(path, {"material.eos.c0": 40.0, "time.end": 0.5})
    assert cfg.material.eos.c0 == 40.0 and cfg.time.end == 0.5


def test_cli_check_reports_one_line_and_exit_2(tmp_path):
    path = write_yaml(tmp_path / "x.yaml", scene(2, material__eos__gamma=0.5))
    p = subprocess.run([sys.executable, "-m", "sphrun.cli", "check", str(path)], capture_output=True, text=True)
    assert p.returncode == 2
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and "material.eos.gamma" in lines[0] and "Traceback" not in p.stderr


def test_every_shipped_config_validates():
    from conftest import ROOT

    paths = sorted((ROOT / "configs").rglob("*.yaml"))
    assert paths
    for p in paths:
        if "sweeps" in p.parts:
            continue
        cfg_of_loaded = load_config(p)
        assert cfg_of_loaded.dimension in (1, 2, 3)


def test_schema_module_stands_alone(tmp_path):
    """sphrun/config.py loads as a file of its own (pydantic only) and validates a scene."""
    import importlib.util
    from pathlib import Path

    import sphrun.config

    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('schema', {str(Path(sphrun.config.__file__))!r})\n"
        "m = importlib.util.module_from_spec(spec); sys.modules['schema'] = m; spec.loader.exec_module(m)\n"
        f"cfg = m.SceneConfig.model_validate({scene(2)!r}); m.check_rules(cfg)\n"
        "print(sorted(k for k in sys.modules if k.startswith('sphrun')), cfg.kernel.hdx)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["[]", "1.3"]
    assert importlib.util.find_spec("sphrun.loading") is not None


def test_bad_formula_names_the_field(tmp_path):
    fields = {"velocity": ["-cos(2*pi*x)", "sin(x"], "pressure": "1000*y"}
    msg = _err(scene(2, particles__blocks__0__fields=fields), tmp_path)
    assert msg == f"{tmp_path / 'x.yaml'}: particles.blocks.0.fields.velocity.1: not a formula ('(' was never closed)"
    msg = _err(scene(2, particles__blocks__0__fields={"density": "1000 + q"}), tmp_path)
    assert msg == f"{tmp_path / 'x.yaml'}: particles.blocks.0.fields.density: unknown name 'q'; allowed: e, pi, x, y"


def test_loading_functions_are_importable_from_config():
    import sphrun
    import sphrun.config as C
    import sphrun.loading as L

    assert C.load_config is L.load_config and C.parse_config is L.parse_config
    assert C.set_dotted is L.set_dotted and C.dump_config is L.dump_config
    assert sphrun.load_config is L.load_config
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        C.nothing


def test_shipped_configs_are_found_by_name_outside_the_source_tree(tmp_path):
    """A copy of the package alone (no repository, no configs/ in the working
    folder) lists its validation and paper configs and loads each of them."""
    import shutil
    from pathlib import Path

    import sphrun

    site = tmp_path / "site"
    shutil.copytree(Path(sphrun.__file__).parent, site / "sphrun", ignore=shutil.ignore_patterns("__pycache__"))
    work = tmp_path / "elsewhere"
    work.mkdir()
    code = (
        "import sphrun, sphrun.paper as P, sphrun.validation as V\n"
        "from sphrun.loading import load_config\n"
        "from sphrun.shipped import package_configs, shipped_configs\n"
        "print(sphrun.__file__)\n"
        "print(P.configs_dir() == package_configs())\n"
        "print(' '.join(shipped_configs('validation')))\n"
        "print(' '.join(shipped_configs('paper')))\n"
        "print(' '.join(sorted(V.CASES)))\n"
        "print(all(V.case(n).config.is_file() for n in V.CASES))\n"
        "print(' '.join(c.name for _, c, _ in P.paper_configs()))\n"
        "print(all(load_config(p).dimension in (1, 2, 3) for d in ('', 'paper', 'validation')\n"
        "          for p in shipped_configs(d).values()))\n"
    )
    env = {k: v for k, v in __import__("os").environ.items() if k != "PYTHONPATH"}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=work,
                       env={**env, "PYTHONPATH": str(site)})
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0] == str(site / "sphrun" / "__init__.py")
    assert lines[1:] == [
        "True",
        "ballistic blast_tube dam_break dam_break_pressure gresho hydrostatic_tank kelvin_helmholtz sedov_2d "
        "sedov_3d sod sod_equal_mass taylor_green wall_shock",
        "funnel_pivot funnel_steady funnel_upward gravity_drop stability_10 stability_100 stability_1000 "
        "stability_500",
        "ballistic blast_tube dam_break dam_break_pressure gresho hydrostatic_tank kelvin_helmholtz sedov_2d "
        "sedov_3d sod sod_equal_mass taylor_green wall_shock",
        "True",
        "stability_10 stability_100 gravity_drop funnel_steady funnel stability_500 stability_1000 "
        "funnel_upward funnel_pivot",
        "True",
    ]


def test_configs_link_points_into_the_package():
    from conftest import ROOT

    link = ROOT / "configs"
    assert link.is_symlink() and link.resolve() == (ROOT / "sphrun" / "configs").resolve()


@pytest.mark.parametrize("text, words", [
    ("base: b.yaml\ngrid: {time.cfl: [0.1]}\nzz: 1\n",
     "zz: unknown key (valid: name, description, base, grid, points, set, metric, repeat, max_steps)"),
    ("base: b.yaml\ngrid: {time.cfl: [0.1]}\nrepeat: 0\n", "repeat: must be greater than or equal to 1, got 0"),
    ("base: b.yaml\ngrid: {time.cfl: [0.1]}\nfixed: 3\n", "set: must be a valid dictionary, got 3"),
    ("base: b.yaml\ngrid: {time.cfl: [0.1]}\nrepeat: " + "x" * 90 + "\n",
     "repeat: must be a valid integer, got '" + "x" * 73),
    ("base: b.yaml\ngrid: {a: 3}\n", "grid.a: must be a valid list, got 3"),
    ("grid: {time.cfl: [0.1]}\n", "base: missing required key"),
    ("base: [1\n  grid: {", "not valid YAML: line 2: expected ',' or ']', but got ':'"),
])
def test_sweep_files_keep_their_wording(tmp_path, text, words):
    """Sweep files go through the same YAML and schema error wording as scenes, in their own words."""
    from sphrun.sweep import load_sweep

    path = tmp_path / "sw.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_sweep(path)
    assert str(exc.value) == f"{path}: {words}"


def test_unreadable_file_is_one_line(tmp_path):
    bad = tmp_path / "bin.yaml"
    bad.write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(ConfigError) as exc:
        load_config(bad)
    assert str(exc.value) == f"{bad}: cannot read: UnicodeDecodeError"
    with pytest.raises(ConfigError) as exc:
        load_config(tmp_path)
    assert str(exc.value) == f"{tmp_path}: cannot read: IsADirectoryError"


@pytest.mark.parametrize("override, words", [
    ({"material__eos__stiffness": 3}, "material.eos.stiffness: unknown key (valid keys: c0, gamma, kind)"),
    ({"particles__blocks__0__colour": 1}, "particles.blocks.0.colour: unknown key (valid keys: arrangement, "
     "boundary, density, energy, fields, hi, hydrostatic, kind, lo, perturb, pressure, spacing, spacing_factor, temperature, velocity)"),
    ({"time__end": "y" * 80}, "time.end: must be a valid number, got '"
     + "y" * 56 + "..."),
    ({"material__eos__gamma": 0.5}, "material.eos.gamma: must be >= 1, got 0.5"),
])
def test_scene_schema_wording(tmp_path, override, words):
    assert _err(scene(2, **override), tmp_path) == f"{tmp_path / 'x.yaml'}: {words}"
