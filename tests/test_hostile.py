"""Hostile input: every bad config, path or environment gets one clear line and
exit code 2 (or a clean run), never a traceback or a partial file passed off."""

import copy
import errno
import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st
from typer.testing import CliRunner

import sphrun
from sphrun.cli import app
from sphrun.errors import SphrunError
from sphrun.io import TrajectoryWriter

from conftest import cfg_of, scene, write_yaml

runner = CliRunner()


def _leaves(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, prefix + (k,))
    elif isinstance(node, list) and node and isinstance(node[0], (dict, list)):
        for i, v in enumerate(node):
            yield from _leaves(v, prefix + (i,))
    else:
        yield prefix


BASE = scene(2, particles__blocks__0__perturb={"pressure": 0.02}, physics={"gravity": [0.0, -9.81]},
             boundaries=[{"kind": "box", "lo": [-1.0, -1.0], "hi": [2.0, 2.0]}], time__end=0.01)
LEAVES = list(_leaves(BASE))


def _get(node, path):
    for k in path:
        node = node[k]
    return node


def _set(node, path, value):
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def _del(node, path):
    for k in path[:-1]:
        node = node[k]
    del node[path[-1]]


NUMERIC_LEAVES = [p for p in LEAVES if isinstance(_get(BASE, p), (int, float)) and not isinstance(_get(BASE, p), bool)]

junk = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12), st.text(max_size=8),
    st.floats(allow_nan=True, allow_infinity=True), st.lists(st.floats(-5, 5), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


def _clean(result, allowed):
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code in allowed, (result.exit_code, result.output)
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        lines = [l for l in result.output.splitlines() if l.strip()]
        assert lines and "error:" in lines[-1]


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_configs_through_check(tmp_path, data):
    cfg = copy.deepcopy(BASE)
    action = data.draw(st.sampled_from(["replace", "delete", "add"]))
    path = data.draw(st.sampled_from(LEAVES))
    if action == "replace":
        _set(cfg, path, data.draw(junk))
    elif action == "delete":
        _del(cfg, path)
    else:
        parent = _get(cfg, path[:-1]) if isinstance(_get(cfg, path[:-1]), dict) else cfg
        parent[data.draw(st.text(min_size=1, max_size=6))] = data.draw(junk)
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(cfg))
    _clean(runner.invoke(app, ["check", str(f)]), {0, 2})


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_numeric_mutations_run_one_step_cleanly(tmp_path, data):
    """Same structure (same compiled engine), hostile numbers: a run of one step
    ends completed, unstable (3) or refused (2), never with a crash."""
    cfg = copy.deepcopy(BASE)
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(NUMERIC_LEAVES))
        _set(cfg, path, data.draw(st.one_of(
            st.floats(-1e6, 1e6), st.sampled_from([0.0, -1.0, 1e-300, 1e300, math.inf, -math.inf, math.nan]))))
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "out"
    _clean(runner.invoke(app, ["run", str(f), "-o", str(out), "--overwrite", "-q", "--max-steps", "1"]), {0, 2, 3})


def test_huge_scene_is_refused_before_allocating(tmp_path):
    data = scene(2, particles__spacing=1e-5)  # 10^10 particles
    f = write_yaml(tmp_path / "huge.yaml", data)
    r = runner.invoke(app, ["run", str(f), "-o", str(tmp_path / "h"), "-q"])
    _clean(r, {2})
    assert "10,000,000,000 particles need about" in r.output and "GiB" in r.output
    assert not (tmp_path / "h").exists()
    r = runner.invoke(app, ["check", str(f)])  # check refuses what run refuses
    _clean(r, {2})
    assert "10,000,000,000 particles need about" in r.output


def test_full_disk_is_a_clean_error_and_the_file_says_failed(tmp_path, monkeypatch):
    real = TrajectoryWriter.write_frame
    calls = {"n": 0}

    def write_frame(self, *a, **k):
        calls["n"] += 1
        if calls["n"] > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(TrajectoryWriter, "write_frame", write_frame)
    with pytest.raises(SphrunError, match="No space left on device"):
        sphrun.run(cfg_of(scene(2, time__end=0.05, output__frames=10)), tmp_path / "full")
    tr = sphrun.load(tmp_path / "full")
    assert tr.status == "failed" and "No space left" in tr.status_reason
    assert len(tr.time) == 2


# ------------------------------------------------------------------- YAML, strictly
def _refused(result, *words):
    """Exit 2, no traceback, one line that holds every word."""
    _clean(result, {2})
    lines = [l for l in result.output.splitlines() if l.strip()]
    assert len(lines) == 1, result.output
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _scene_text(**overrides):
    return yaml.safe_dump(scene(2, **overrides), sort_keys=False)


def _bomb(levels=9, width=10):
    lines = [f"l0: &l0 [{', '.join(['lol'] * width)}]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text, words", [
    (_bomb(), "expands to more than 1,000,000 nodes"),
    ("a: &a [*a]\n", "a cycle"),
    ("a0: &a0 " + "[" * 50 + "1" + "]" * 50 + "\n"
     + "".join(f"a{i}: &a{i} " + "[" * 50 + f"*a{i - 1}" + "]" * 50 + "\n" for i in range(1, 30)),
     "nested more than 64 levels deep once its aliases are followed"),
    ("description: " + "[" * 100_000 + "]" * 100_000 + "\n", "nested more than 64 levels deep"),
    ("".join(" " * i + f"k{i}:\n" for i in range(500)), "nested more than 64 levels deep"),
    ("".join(f"a{i}: &a{i} 1\n" for i in range(1001)) + "x: [" + ", ".join(f"*a{i}" for i in range(1001)) + "]\n",
     "more than 1000 aliases"),
])
def test_alias_bombs_and_deep_nesting_are_refused_while_parsing(tmp_path, text, words):
    f = tmp_path / "bomb.yaml"
    f.write_text(_scene_text() + text if not text.startswith("l0") else text)
    _refused(runner.invoke(app, ["run", str(f), "-o", str(tmp_path / "out"), "-q"]), str(f), words)
    assert not (tmp_path / "out").exists()


def test_alias_bomb_in_a_sweep_file_is_refused(tmp_path):
    f = tmp_path / "sw.yaml"
    f.write_text("base: b.yaml\n" + _bomb() + "grid: {time.cfl: *l8}\n")
    _refused(runner.invoke(app, ["sweep", str(f), "--dry-run"]), str(f), "expands to more than")


def test_duplicate_key_is_an_error_naming_the_key(tmp_path):
    f = tmp_path / "dup.yaml"
    f.write_text(_scene_text().replace("  end: 0.05\n", "  end: 0.05\n  end: 1000000.0\n"))
    line = _refused(runner.invoke(app, ["run", str(f), "-o", str(tmp_path / "out"), "-q"]),
                    f"{f}: time.end: duplicate key")
    assert "first at line" in line
    assert not (tmp_path / "out").exists()
    f.write_text(_scene_text() + "time: {end: 1.0e6}\n")
    _refused(runner.invoke(app, ["check", str(f)]), f"{f}: time: duplicate key")


def test_oversized_config_is_refused_before_parsing(tmp_path):
    f = tmp_path / "big.yaml"
    f.write_text(_scene_text() + ("# " + "x" * 1000 + "\n") * 3000)
    _refused(runner.invoke(app, ["check", str(f)]), str(f), "larger than the 2 MiB")


def test_huge_integer_is_one_line(tmp_path):
    f = tmp_path / "int.yaml"
    f.write_text(_scene_text().replace("seed: 3", "seed: " + "7" * 5000))
    _refused(runner.invoke(app, ["check", str(f)]), str(f), "an integer of 5000 digits")
    _refused(runner.invoke(app, ["check", str(f.with_name("ok.yaml")), "--set", "time.end=" + "9" * 5000]),
             "--set time.end: value refused: an integer of 5000 digits")


@pytest.mark.parametrize("kind", ["fifo", "directory", "device"])
def test_config_that_is_not_a_regular_file_is_refused_at_once(tmp_path, kind):
    """Through a real process with a timeout: a FIFO opened for reading would block."""
    import os
    import subprocess
    import sys

    path = {"fifo": tmp_path / "pipe.yaml", "directory": tmp_path, "device": "/dev/zero"}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    p = subprocess.run([sys.executable, "-m", "sphrun.cli", "run", str(path), "-o", str(tmp_path / "out"), "-q"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert f"error: {path}: cannot read: " in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert {"fifo": "a FIFO", "directory": "IsADirectoryError", "device": "a character device"}[kind] in p.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("item, words", [
    ("particles.blocks.9.lo=1", "particles.blocks.9.lo: cannot set: particles.blocks has 1 entry: no index 9"),
    ("particles.spacing.x=1", "particles.spacing.x: cannot set: particles.spacing is a number (0.1)"),
    ("particles.blocks.x.lo=1", "particles.blocks.x.lo: cannot set: particles.blocks is a list: 'x' is not an index"),
    ("particles.blocks.-1.lo=1", "particles.blocks.-1.lo: cannot set: particles.blocks is a list"),
    ("particles.blocks." + "9" * 5000 + ".lo=1", "cannot set: particles.blocks is a list"),
    ("name.x=1", "name.x: cannot set: name is a str ('test')"),
])
def test_set_paths_that_cannot_be_set_are_one_line(tmp_path, item, words):
    f = write_yaml(tmp_path / "s.yaml", scene(2))
    for cmd in (["check", str(f)], ["run", str(f), "-o", str(tmp_path / "out"), "-q"]):
        _refused(runner.invoke(app, [*cmd, "--set", item]), f"{f}: ", words)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value, words", [
    ("{a: 1, a: 2}", "value refused: a: duplicate key"),
    ("&x [*x]", "value refused: an alias refers to a node that holds it"),
    ("[1", "value refused: not valid YAML"),
])
def test_set_values_are_parsed_strictly(tmp_path, value, words):
    f = write_yaml(tmp_path / "s.yaml", scene(2))
    _refused(runner.invoke(app, ["check", str(f), "--set", f"output.frames={value}"]), "--set output.frames: ", words)


def test_null_on_a_set_path_becomes_a_mapping(tmp_path):
    f = write_yaml(tmp_path / "s.yaml", scene(2, physics={"viscosity": None}))
    r = runner.invoke(app, ["check", str(f), "--set", "physics.viscosity.nu=1e-6"])
    assert r.exit_code == 0, r.output
    assert "viscosity" in r.output.lower()


# -------------------------------------------------------------------- no coercion
@pytest.mark.parametrize("key, value, words", [
    ("output__frames", True, "output.frames: must be a valid integer, got True"),
    ("time__end", "0.05", "time.end: must be a valid number, got '0.05'"),
    ("time__end", True, "time.end: must be a valid number, got True"),
    ("seed", 3.0, "seed: must be a valid integer, got 3.0"),
    ("dimension", True, "dimension: must be 1, 2 or 3, got True"),
    ("dimension", 2.0, "dimension: must be 1, 2 or 3, got 2.0"),
    ("particles__blocks__0__boundary", 1, "particles.blocks.0.boundary: must be a valid boolean, got 1"),
    ("domain__lo", [-1.0, "0"], "domain.lo.1: must be a valid number, got '0'"),
])
def test_no_coercion_of_booleans_and_strings_into_numbers(tmp_path, key, value, words):
    f = write_yaml(tmp_path / "c.yaml", scene(2, **{key: value}))
    _refused(runner.invoke(app, ["check", str(f)]), f"{f}: {words}")
    _refused(runner.invoke(app, ["run", str(f), "-o", str(tmp_path / "out"), "-q"]), words)
    assert not (tmp_path / "out").exists()


def test_set_value_in_quotes_is_a_string_not_a_number(tmp_path):
    f = write_yaml(tmp_path / "c.yaml", scene(2))
    _refused(runner.invoke(app, ["check", str(f), "--set", "time.end='0.05'"]), "time.end: must be a valid number")


def test_integers_and_exponent_forms_are_numbers(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text(_scene_text().replace("end: 0.05", "end: 1").replace("spacing: 0.1", "spacing: 1e-1")
                 + "physics: {viscosity: {nu: 1E-6}}\n")
    r = runner.invoke(app, ["check", str(f), "--set", "kernel.hdx=13e-1"])
    assert r.exit_code == 0, r.output
    from sphrun.loading import load_config

    cfg = load_config(f, {"kernel.hdx": 1.3})
    assert cfg.time.end == 1.0 and cfg.particles.spacing == 0.1 and cfg.physics.viscosity.nu == 1e-6


def test_sweep_file_numbers_are_not_coerced(tmp_path):
    write_yaml(tmp_path / "b.yaml", scene(2))
    f = tmp_path / "sw.yaml"
    f.write_text("base: b.yaml\ngrid: {time.cfl: [0.1]}\nrepeat: true\n")
    _refused(runner.invoke(app, ["sweep", str(f), "--dry-run"]), f"{f}: repeat: must be a valid integer")


# -------------------------------------------------------------------- scene names
@pytest.mark.parametrize("name", ["..", ".", "a/b", "../x", "a\x00b", "a\\b", "n" * 201])
def test_scene_name_must_be_a_single_folder_name(tmp_path, name):
    res = tmp_path / "top" / "results"
    res.mkdir(parents=True)
    f = write_yaml(tmp_path / "c.yaml", scene(2, name=name))
    _refused(runner.invoke(app, ["run", str(f), "--results", str(res), "-q"]), f"{f}: name: must be a ")
    assert list((tmp_path / "top").iterdir()) == [res] and list(res.iterdir()) == []
    _refused(runner.invoke(app, ["check", str(tmp_path / "c.yaml"), "--set", "name=x", "--set", f"name={name!r}"])
             if "\x00" not in name else runner.invoke(app, ["check", str(f)]), "name: must be a ")


def test_default_name_from_a_file_name_with_spaces_is_made_valid(tmp_path):
    from sphrun.loading import load_config

    data = {k: v for k, v in scene(2, time__end=0.001).items() if k != "name"}
    f = write_yaml(tmp_path / "my scene (v2).yaml", data)
    assert load_config(f).name == "my_scene__v2_"
    assert load_config(write_yaml(tmp_path / "...yaml", data)).name == "__"
    r = runner.invoke(app, ["run", str(f), "--results", str(tmp_path / "res"), "-q", "--max-steps", "1"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "res" / "my_scene__v2_" / "trajectory.h5").is_file()
    assert [p.name for p in (tmp_path / "res").iterdir()] == ["my_scene__v2_"]


@pytest.mark.parametrize("name", ["..", "."])
def test_sweep_name_must_be_a_single_folder_name(tmp_path, name):
    write_yaml(tmp_path / "b.yaml", scene(2))
    f = tmp_path / "sw.yaml"
    f.write_text(f"name: '{name}'\nbase: b.yaml\ngrid: {{time.cfl: [0.1]}}\n")
    _refused(runner.invoke(app, ["sweep", str(f), "--dry-run", "--results", str(tmp_path / "r")]),
             f"{f}: name: must be a single folder name")


# ----------------------------------------------------------------------- formulas
def _formula_scene(tmp_path, formula, field="velocity"):
    data = scene(2)
    fields = {"velocity": [formula, "0"]} if field == "velocity" else {field: formula}
    data["particles"]["blocks"][0]["fields"] = fields
    return write_yaml(tmp_path / "f.yaml", data)


FORMULA_KEY = "particles.blocks.0.fields.velocity.0: "


def _balanced(depth):
    """A sum of 2**depth x's as a balanced tree: many terms, little nesting."""
    return "x" if depth == 0 else f"({_balanced(depth - 1)}+{_balanced(depth - 1)})"


@pytest.mark.parametrize("formula, words", [
    ("minimum(x, 0, x)", "minimum() takes 2 arguments, got 3"),   # the third would be numpy's out
    ("sin(x, x)", "sin() takes 1 argument, got 2"),
    ("sin(x, out=x)", "keyword arguments are not allowed"),
    ("maximum(*[x, y])", "'*' arguments are not allowed"),
    ("where(x > 0.5)", "where() takes 3 arguments, got 1"),
    ("minimum(x)", "minimum() takes 2 arguments, got 1"),
    ("x[0]", "indexing is not allowed"),
    ("x.real", "attributes are not allowed"),
    ("1 if x > 0.5 else 0", "'a if c else b' is not allowed in a formula; use where(c, a, b)"),
    ("0.1 < x < 0.5", "chained comparisons (a < x < b) are not allowed"),
    ("x > 0 and y > 0", "'and' / 'or' are not allowed"),
    ("sin", "'sin' is a function"),
    ("True", "only numbers are allowed as constants"),
    ("x ** 5000", "exponent 5000 is larger than 1000"),
    ("x ** -5000", "exponent -5000 is larger than 1000"),
    ("12345678901234567890 * x", "integer literal larger than"),
    ("-" * 100_000 + "x", "longer than 2000 characters"),
    ("+".join(["x"] * 200_000), "longer than 2000 characters"),
    ("-" * 1500 + "x", "nested more than 64 levels deep"),
    ("(" * 300 + "x" + ")" * 300, "not a formula"),
    ("*".join(["x"] * 100), "nested more than 64 levels deep"),
    (_balanced(8), "more than 500 terms"),
    ("x\x00", "not a formula"),
])
def test_formula_refused_before_evaluation(tmp_path, formula, words):
    f = _formula_scene(tmp_path, formula)
    _refused(runner.invoke(app, ["check", str(f)]), f"{f}: {FORMULA_KEY}", words)
    _refused(runner.invoke(app, ["run", str(f), "-o", str(tmp_path / "out"), "-q"]), FORMULA_KEY, words)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("formula, field", [
    ("9**9**9", "velocity"), ("(x + 1) ** 9 ** 9", "velocity"), ("1 / 0 * x", "velocity"), ("1 // 0", "velocity"),
    ("0.0 ** -1", "velocity"), ("x % 0", "velocity"), ("exp(1000 * x)", "velocity"), ("10 ** 400", "velocity"),
    ("log(x - 5)", "velocity"), ("1000 / (x - 0.05)", "pressure"), ("sqrt(-1 - y)", "density"),
])
def test_formula_overflow_or_division_by_zero_is_one_line_in_check_and_run(tmp_path, formula, field):
    """``check`` evaluates every formula at every particle, as ``run`` does: both refuse."""
    f = _formula_scene(tmp_path, formula, field)
    key = FORMULA_KEY if field == "velocity" else f"particles.blocks.0.fields.{field}: "
    _refused(runner.invoke(app, ["check", str(f)]), f"{f}: {key}", "is not finite at")
    _refused(runner.invoke(app, ["run", str(f), "-o", str(tmp_path / "out"), "-q"]), key, "is not finite at")
    assert not (tmp_path / "out").exists()


def test_exponent_tower_does_not_hang_run(tmp_path):
    import subprocess
    import sys

    f = _formula_scene(tmp_path, "9**9**9**9")
    p = subprocess.run([sys.executable, "-m", "sphrun.cli", "run", str(f), "-o", str(tmp_path / "out"), "-q"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert FORMULA_KEY in p.stderr and "is not finite" in p.stderr
    assert not (tmp_path / "out").exists()


def test_valid_formulas_still_pass_and_never_write_the_positions(tmp_path):
    import numpy as np

    from sphrun.expressions import compile_formula

    for formula in ("-cos(2*pi*x) * sin(2*pi*y)", "where(x > 0.5, 1, 2) * y", "(x > 0.2) * (x < 0.8)",
                    "minimum(x, y) + maximum(x, 0.5) - abs(-x) + arctan2(y, x + 1)", "x ** 2 // 0.1 % 3", "7"):
        f = _formula_scene(tmp_path, formula)
        r = runner.invoke(app, ["check", str(f)])
        assert r.exit_code == 0, (formula, r.output)
        x = np.random.default_rng(1).random((50, 2))
        before = x.copy()
        value = compile_formula(formula, 2)(x)
        assert value.shape == (50,) and value.dtype == np.float64 and np.all(np.isfinite(value))
        assert np.array_equal(x, before)
    assert compile_formula("where(x > 0.5, 1, 2)", 2)(np.array([[0.2, 0.0], [0.7, 0.0]])).tolist() == [2.0, 1.0]
    assert compile_formula("(x > 0.2) * (x < 0.8)", 1)(np.array([[0.1], [0.5], [0.9]])).tolist() == [0.0, 1.0, 0.0]


_TOKENS = ["x", "y", "z", "pi", "e", "1", "0", "2.5", "1e308", "9", "+", "-", "*", "/", "**", "%", "//", "(", ")",
           ",", "<", "==", "sin(", "where(", "minimum(", "log(", "sqrt(", " if ", " else ", "[", "]", ".", "=",
           "out", "lambda", "__class__", "'", "not "]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(tokens=st.lists(st.sampled_from(_TOKENS), min_size=1, max_size=25))
def test_random_formulas_are_ok_or_one_line(tmp_path, tokens):
    """Through check, and through the evaluator itself: a value per particle or a
    FormulaError, never another exception and never a write into the positions."""
    import numpy as np

    from sphrun.expressions import FormulaError, compile_formula

    text = "".join(tokens)
    f = _formula_scene(tmp_path, text)
    r = runner.invoke(app, ["check", str(f)])
    _clean(r, {0, 2})
    if r.exit_code == 2:
        assert len([l for l in r.output.splitlines() if l.strip()]) == 1
        assert FORMULA_KEY in r.output or "not valid YAML" in r.output or "must be a valid string" in r.output
    x = np.random.default_rng(0).random((20, 3))
    before = x.copy()
    try:
        value = compile_formula(text, 3)(x)
    except FormulaError as exc:
        assert "\n" not in str(exc)
    else:
        assert value.shape == (20,) and value.dtype == np.float64
    assert np.array_equal(x, before)


def test_formula_out_of_memory_is_one_line(tmp_path, monkeypatch):
    import ast

    from sphrun import expressions

    def no_memory(a, b):
        raise MemoryError

    monkeypatch.setitem(expressions._BINOPS, ast.Mult, no_memory)
    f = _formula_scene(tmp_path, "2 * x")
    _refused(runner.invoke(app, ["check", str(f)]), f"{f}: {FORMULA_KEY}needs more memory than is available")


# ------------------------------------------------------------ links in the output
@pytest.mark.parametrize("name", ["trajectory.h5", "config.yaml", "summary.json", "trajectory.xdmf"])
@pytest.mark.parametrize("overwrite", [False, True])
def test_a_link_named_like_an_output_file_is_never_written_through(tmp_path, name, overwrite):
    f = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.001))
    out = tmp_path / "out"
    out.mkdir()
    target = tmp_path / "elsewhere" / "victim"
    target.parent.mkdir()
    (out / name).symlink_to(target)  # dangling: writing through it would create the victim
    r = runner.invoke(app, ["run", str(f), "-o", str(out), "-q", "--max-steps", "1"]
                      + (["--overwrite"] if overwrite else []))
    _refused(r, f"{out / name}: is a symbolic link")
    assert not target.exists() and (out / name).is_symlink()
    assert sorted(p.name for p in out.iterdir()) == [name]
    target.write_text("mine\n")  # a live link: the file it points to stays as it is
    _refused(runner.invoke(app, ["run", str(f), "-o", str(out), "-q", "--overwrite"]), "is a symbolic link")
    assert target.read_text() == "mine\n"


def test_resume_refuses_a_link_in_the_run_folder(tmp_path):
    f = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.01))
    out = tmp_path / "out"
    r = runner.invoke(app, ["run", str(f), "-o", str(out), "-q", "--max-steps", "2"])
    assert r.exit_code == 0 and (out / "trajectory.h5").is_file(), r.output
    (out / "summary.json").unlink()
    victim = tmp_path / "victim.json"
    (out / "summary.json").symlink_to(victim)
    _refused(runner.invoke(app, ["resume", str(out), "-q"]), f"{out / 'summary.json'}: is a symbolic link")
    assert not victim.exists()


def test_user_files_named_like_sphruns_temporary_files_are_left_alone(tmp_path):
    f = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.001))
    out = tmp_path / "out"
    out.mkdir()
    (out / "trajectory.xdmf.tmp").write_text("user notes\n")
    (out / ".sphrun-write-test").write_text("user probe\n")
    victim = tmp_path / "victim"
    (out / ".sphrun-write-test-link").symlink_to(victim)
    r = runner.invoke(app, ["run", str(f), "-o", str(out), "-q", "--max-steps", "1"])
    assert r.exit_code == 0, r.output
    assert (out / "trajectory.xdmf.tmp").read_text() == "user notes\n"
    assert (out / ".sphrun-write-test").read_text() == "user probe\n"
    assert not victim.exists()
    assert (out / "trajectory.xdmf").read_text().startswith("<?xml")
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp") and p.name != "trajectory.xdmf.tmp"]
    mode = (out / "trajectory.xdmf").stat().st_mode & 0o777
    assert mode == (out / "config.yaml").stat().st_mode & 0o777  # as plainly created files, not 0600


@pytest.mark.parametrize("name, text", [
    ("config.yaml", "# my notes on this scene\nname: mine\n"),
    ("summary.json", '{"my": "results"}\n'),
    ("trajectory.h5", "not HDF5 at all\n"),
    ("trajectory.xdmf", "<?xml version='1.0'?><Xdmf><Domain/></Xdmf>\n"),
])
def test_overwrite_replaces_only_files_sphrun_wrote(tmp_path, name, text):
    """--overwrite replaces sphrun's own output files, and refuses (one line, nothing
    touched) a user's file that only shares a name with one."""
    f = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.001))
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text(text)
    _refused(runner.invoke(app, ["run", str(f), "-o", str(out), "-q", "--overwrite"]),
             f"{out / name}: not a file sphrun wrote", "only sphrun's own files")
    assert (out / name).read_text() == text and sorted(p.name for p in out.iterdir()) == [name]


def test_overwrite_replaces_an_empty_trajectory_left_by_a_kill_at_its_creation(tmp_path):
    f = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.001))
    out = tmp_path / "out"
    out.mkdir()
    (out / "trajectory.h5").write_bytes(b"")
    r = runner.invoke(app, ["run", str(f), "-o", str(out), "-q", "--overwrite"])
    assert r.exit_code == 0, r.output
    assert sphrun.load(out).status == "completed"


def test_overwrite_replaces_an_earlier_run_including_an_older_unmarked_config(tmp_path):
    """A run's own files are replaced; a config.yaml written before it carried the
    header counts as sphrun's where it is the config its trajectory holds."""
    import sphrun
    from sphrun.runner import CONFIG_HEADER, written_by_sphrun

    f = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.001))
    out = tmp_path / "out"
    assert runner.invoke(app, ["run", str(f), "-o", str(out), "-q"]).exit_code == 0
    assert all(written_by_sphrun(out / n) for n in ("trajectory.h5", "trajectory.xdmf", "config.yaml",
                                                    "summary.json"))
    text = (out / "config.yaml").read_text()
    (out / "config.yaml").write_text(text[len(CONFIG_HEADER):])  # as older sphrun wrote it
    assert written_by_sphrun(out / "config.yaml")
    (out / "config.yaml").write_text(text[len(CONFIG_HEADER):] + "# edited\n")
    assert not written_by_sphrun(out / "config.yaml")
    (out / "config.yaml").write_text(text)
    r = runner.invoke(app, ["run", str(f), "-o", str(out), "-q", "--overwrite"])
    assert r.exit_code == 0, r.output
    assert sphrun.load(out).status == "completed"


def test_vary_values_are_parsed_strictly(tmp_path):
    f = write_yaml(tmp_path / "s.yaml", scene(2))
    r = runner.invoke(app, ["stability", str(f), "--vary", "time.cfl=&a [*a]", "--results", str(tmp_path / "st")])
    _refused(r, "--vary time.cfl=&a [*a]: value refused: an alias refers to a node that holds it")
    assert not (tmp_path / "st").exists()


@pytest.mark.parametrize("change", [
    {"physics": {"gravity": [0.0, -1e308]}},                      # force limit: dt ~ 1e-155 s
    {"particles.blocks.0.pressure": 1e300, "material.eos.c0": 3e8},   # sound speed: dt ~ 1e-160 s
])
def test_a_time_step_that_cannot_reach_the_end_stops_the_run(tmp_path, change):
    """A scene whose time step falls to 1e-155 s would take ~1e153 steps to its end
    (and ran for ever at t = 0): the run stops as unstable at once, exit 3, and says why."""
    data = scene(2)
    for key, value in change.items():
        if "." in key:
            node = data
            *path, last = key.split(".")
            for p in path:
                node = node[int(p)] if p.isdigit() else node[p]
            node[last] = value
        else:
            data[key] = {**data.get(key, {}), **value}
    cfg = write_yaml(tmp_path / "tiny_dt.yaml", data)
    r = runner.invoke(app, ["run", str(cfg), "-o", str(tmp_path / "out"), "--max-steps", "100000"])
    assert r.exit_code == 3, r.output
    assert "time step too small to reach the end" in r.output
    tr = sphrun.load(tmp_path / "out")
    assert tr.status == "unstable" and tr.status_step <= 2


def test_a_periodic_axis_too_short_for_the_neighbour_search_is_refused_before_compiling(tmp_path):
    """A periodic box that holds three kernel supports of the start's h but not
    three cells of 2 h_max + skin (adaptive h, whose cap is twice the start's h):
    one line naming domain.periodic, the lengths and what to change, exit 2."""
    f = tmp_path / "p.yaml"
    f.write_text(_scene_text(domain={"lo": [0.0, 0.0], "hi": [1.0, 1.0], "periodic": [True, True]},
                             particles={"spacing": 0.05, "blocks": [{"kind": "lattice", "lo": [0, 0], "hi": [1, 1]}]},
                             kernel={"hdx": 2.5, "adaptive": True}))  # 3 supports of h fit, 3 cells of h_max do not
    _refused(runner.invoke(app, ["run", str(f), "-o", str(tmp_path / "out"), "-q"]), str(f), "domain.periodic",
             "periodic axis x is 1 m long", "kernel.h_max")


def test_a_run_folder_in_use_is_locked(tmp_path):
    """While a run writes a folder, a second run with --overwrite and a resume of it
    are refused in one line naming the process; the first run completes untouched."""
    import signal
    import subprocess
    import sys
    import time

    import sphrun

    f = write_yaml(tmp_path / "s.yaml", scene(2, particles__spacing=0.02, time__end=50.0, output__frames=5000))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "sphrun.cli"]
    first = subprocess.Popen([*cmd, "run", str(f), "-o", str(out), "-q"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while not (out / "trajectory.h5").exists() and time.time() < deadline:
            time.sleep(0.2)
        time.sleep(0.5)
        for args in (["run", str(f), "-o", str(out), "-q", "--overwrite"], ["resume", str(out), "-q"]):
            p = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=300)
            lines = [line for line in p.stderr.splitlines() if line.strip()]
            assert p.returncode == 2 and len(lines) == 1, p.stderr
            assert f"{out}: in use by another sphrun run (pid {first.pid})" in lines[0]
        # a running run can be read: info and report do not need HDF5's file lock
        p = subprocess.run([*cmd, "info", str(out)], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0 and "status running" in p.stdout, p.stdout + p.stderr
        p = subprocess.run([*cmd, "report", str(out)], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0 and "skipped" not in p.stderr and (out / "report.html").exists(), p.stderr
        assert first.poll() is None  # still running
        first.send_signal(signal.SIGINT)
        first.wait(timeout=300)
    finally:
        if first.poll() is None:
            first.kill()
    assert sphrun.load(out).status == "interrupted"  # its own stop, not a second writer's damage
    p = subprocess.run([*cmd, "resume", str(out), "-q", "--max-steps", "5"], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr  # the lock went with the process


@pytest.fixture
def small_disk(tmp_path):
    """A real small filesystem (a 12 MiB tmpfs; root only), grown by the test to free space."""
    import subprocess

    mnt = tmp_path / "disk"
    mnt.mkdir()
    if os.getuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=12M", "tmpfs", str(mnt)],
                                          capture_output=True).returncode != 0:
        pytest.skip("needs root to mount a small tmpfs")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_real_full_disk_stops_the_run_and_loses_nothing(tmp_path, small_disk):
    """A run whose frames outgrow a 12 MiB disk stops with one line (exit 2) before
    the write that would not fit; the file reads; once space is freed, resume ends
    the run with the frames a run on a roomy disk writes, bit for bit."""
    import subprocess
    import sys

    import h5py

    import sphrun

    f = write_yaml(tmp_path / "s.yaml", scene(2, particles__spacing=0.02, time__end=0.4, output__frames=200))
    cmd = [sys.executable, "-m", "sphrun.cli"]
    out = small_disk / "run"
    p = subprocess.run([*cmd, "run", str(f), "-o", str(out), "-q"], capture_output=True, text=True, timeout=600)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert f"{out}: disk full: " in lines[0] and f"sphrun resume {out}" in lines[0]
    tr = sphrun.load(out)
    assert tr.status == "failed" and "disk full" in tr.status_reason and 5 < len(tr.time) < 201
    p = subprocess.run([*cmd, "info", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and "status failed" in p.stdout
    subprocess.run(["mount", "-o", "remount,size=128M", str(small_disk)], check=True)
    p = subprocess.run([*cmd, "resume", str(out), "-q"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    ref = tmp_path / "ref"
    assert subprocess.run([*cmd, "run", str(f), "-o", str(ref), "-q"], capture_output=True,
                          timeout=600).returncode == 0
    with h5py.File(out / "trajectory.h5", "r") as a, h5py.File(ref / "trajectory.h5", "r") as b:
        for name in ("position", "velocity", "density", "pressure"):
            assert np.array_equal(a[f"particles/fluid/{name}/value"][...], b[f"particles/fluid/{name}/value"][...])


def test_a_run_stopped_before_its_first_frame_is_refused_in_one_line(tmp_path):
    """No checkpoint yet (killed or stopped in the engine's start-up): info says so,
    resume refuses in one line, report skips it."""
    import subprocess
    import sys

    from sphrun.io import TrajectoryWriter

    out = tmp_path / "r"
    out.mkdir()
    w = TrajectoryWriter(out / "trajectory.h5", dim=2, mass=np.ones(4), domain_lo=[0, 0], domain_hi=[1, 1],
                         fields=["position", "velocity", "density", "pressure"], config_text="{}\n", terms=[],
                         provenance={}, creator_version="test")
    w.close()
    cmd = [sys.executable, "-m", "sphrun.cli"]
    p = subprocess.run([*cmd, "info", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and "0 frames, no frame written" in p.stdout, p.stdout + p.stderr
    p = subprocess.run([*cmd, "resume", str(out), "-q"], capture_output=True, text=True, timeout=300)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "stopped before its first frame" in lines[0], p.stderr
    p = subprocess.run([*cmd, "report", str(out)], capture_output=True, text=True, timeout=300)
    assert "Traceback" not in p.stderr and "skipped" in p.stderr, p.stderr


def test_a_sweep_on_a_full_disk_says_so_in_its_rows_and_keeps_its_table(tmp_path, small_disk):
    """Runs that outgrow the disk are rows failed with the reason (the sweep goes on);
    when not even sweep.csv fits, one line, exit 2, and the table written before stays."""
    import csv
    import subprocess
    import sys

    write_yaml(tmp_path / "base.yaml", scene(2, particles__spacing=0.02, time__end=0.2, output__frames=100))
    sweep = write_yaml(tmp_path / "big.yaml", {"name": "big", "base": "base.yaml",
                                               "grid": {"kernel.hdx": [1.2, 1.3]}})
    cmd = [sys.executable, "-m", "sphrun.cli", "sweep", str(sweep), "--results", str(small_disk / "res"), "-q",
           "--serial"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    table = small_disk / "res" / "big" / "sweep.csv"
    rows = list(csv.DictReader(table.open()))
    assert [r["status"] for r in rows] == ["failed", "failed"] and all("disk full" in r["reason"] for r in rows)
    before = table.read_bytes()
    with open(small_disk / "filler", "wb") as f:  # the rest of the disk
        try:
            while True:
                f.write(bytes(1 << 16))
                f.flush()
        except OSError:
            pass
    p = subprocess.run([*cmd, "--rerun"], capture_output=True, text=True, timeout=600)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "No space left on device" in lines[0], p.stderr
    assert table.read_bytes() == before


# ------------------------------------------------- property-based: names and --set paths
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.text(st.characters(blacklist_categories=("Cs",)), min_size=0, max_size=12)
       | st.sampled_from(["..", ".", "a/..", "~", "-", "results", " x ", "a\\b"]))
def test_any_scene_name_is_one_folder_inside_results_or_one_line(tmp_path_factory, name):
    """Whatever the scene's name, a run writes into exactly one new folder directly
    inside --results, named as given, or is refused in one line writing nothing."""
    top = tmp_path_factory.mktemp("names")
    res = top / "results"
    res.mkdir()
    f = top / "c.yaml"
    f.write_text(yaml.safe_dump({**scene(2, time__end=0.001), "name": name}, allow_unicode=True))
    r = runner.invoke(app, ["run", str(f), "--results", str(res), "-q", "--max-steps", "1"])
    _clean(r, {0, 2})
    assert sorted(p.name for p in top.iterdir()) == ["c.yaml", "results"]
    made = list(res.iterdir())
    if r.exit_code == 0:
        assert len(made) == 1 and made[0].name == name and made[0].parent == res
        assert (made[0] / "trajectory.h5").is_file() and not made[0].is_symlink()
    else:
        assert made == [] and "name: " in r.output


_KEYS = st.sampled_from(["particles", "blocks", "0", "1", "9", "-1", "lo", "hi", "spacing", "x", "time", "end",
                         "output", "frames", "material", "eos", "kind", "name", "kernel", "hdx", "", "99999999999"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.lists(_KEYS, min_size=1, max_size=5), value=st.sampled_from(
    ["1", "0.5", "-1", "[0, 1]", "{}", "null", "true", "abc", "'0.05'", "1e400", "[", "{a: 1, a: 2}"]))
def test_any_set_path_and_value_is_ok_or_one_line(tmp_path, path, value):
    """`--set` with any dotted path and value: check either accepts the scene or
    names the key in one line (exit 2); never a traceback."""
    f = tmp_path / "s.yaml"
    if not f.exists():
        write_yaml(f, scene(2))
    key = ".".join(path)
    r = runner.invoke(app, ["check", str(f), "--set", f"{key}={value}"])
    _clean(r, {0, 2})
    if r.exit_code == 2:
        assert len([line for line in r.output.splitlines() if line.strip()]) == 1, r.output


@pytest.mark.slow
@pytest.mark.quiet
def test_a_long_runs_memory_stays_flat(tmp_path):
    """A run of tens of thousands of steps a second: resident memory between 4 s and
    14 s grows by less than 1.5 MiB/s (it grew by 9 MiB/s when every step's
    observables stayed in memory and HDF5's chunk cache was left at h5py's default;
    0.1 MiB/s now, benchmarks/output_memory.py)."""
    import signal
    import subprocess
    import sys
    import time

    import psutil

    f = write_yaml(tmp_path / "long.yaml", scene(2, particles__spacing=0.25, time={"end": 1.0e6, "dt": 0.001},
                                                 output__frames=1))
    proc = subprocess.Popen([sys.executable, "-m", "sphrun.cli", "run", str(f), "-o", str(tmp_path / "r"), "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        me = psutil.Process(proc.pid)
        deadline = time.time() + 120
        while not (tmp_path / "r" / "trajectory.h5").exists() and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(4)
        r1, t1 = me.memory_info().rss, time.time()
        time.sleep(10)
        r2, t2 = me.memory_info().rss, time.time()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)
    steps = sphrun.load(tmp_path / "r").summary["steps"]
    assert steps > 50_000, steps
    assert (r2 - r1) / 2**20 / (t2 - t1) < 1.5, ((r2 - r1) / 2**20, t2 - t1)


def _reference_run(tmp_path, **overrides):
    """(the CLI, a scene file with ``overrides``, the folder of its run made alone),
    the run made once per test function (hypothesis draws share tmp_path)."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "sphrun.cli"]
    f = write_yaml(tmp_path / "s.yaml", scene(2, **overrides))
    ref = tmp_path / "ref"
    if not (ref / "trajectory.h5").exists():
        assert subprocess.run([*cmd, "run", str(f), "-o", str(ref), "-q"], capture_output=True,
                              timeout=600).returncode == 0
    return cmd, f, ref


def _assert_same_frames(out, ref, label):
    """The frames of two runs' trajectories agree bit for bit."""
    import h5py

    with h5py.File(out / "trajectory.h5", "r") as a, h5py.File(ref / "trajectory.h5", "r") as b:
        for name in ("position", "velocity", "density", "pressure"):
            key = f"particles/fluid/{name}/value"
            assert np.array_equal(a[key][...], b[key][...]), (label, name)


@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kib=st.integers(min_value=16, max_value=12 * 1024))
def test_a_disk_of_any_size_stops_the_run_in_one_line_and_loses_nothing(tmp_path, kib):
    """A real tmpfs of any size from 16 KiB (too small for the first file) to 12 MiB
    (a run of 200 frames needs about 30 MiB): the run completes or stops with one
    line, exit 2, never a traceback; once the disk is grown, resume finishes it
    with the frames of a run on a roomy disk, bit for bit, or, where it stopped
    before its first frame, refuses in one line and a run with --overwrite
    completes there."""
    import subprocess
    import tempfile

    if os.getuid() != 0:
        pytest.skip("needs root to mount a small tmpfs")
    cmd, f, ref = _reference_run(tmp_path, particles__spacing=0.02, time__end=0.4, output__frames=200)
    mnt = Path(tempfile.mkdtemp(dir=tmp_path))
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        out = mnt / "run"
        p = subprocess.run([*cmd, "run", str(f), "-o", str(out), "-q"], capture_output=True, text=True, timeout=600)
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        assert "Traceback" not in p.stderr, p.stderr
        assert p.returncode == 0 or (p.returncode == 2 and len(lines) == 1), (kib, p.returncode, p.stderr)
        subprocess.run(["mount", "-o", "remount,size=128M", str(mnt)], check=True)
        if p.returncode == 2:
            p = subprocess.run([*cmd, "resume", str(out), "-q"], capture_output=True, text=True, timeout=600)
            lines = [line for line in p.stderr.splitlines() if line.strip()]
            assert "Traceback" not in p.stderr and p.returncode in (0, 2), (kib, p.stderr)
            if p.returncode == 2:   # nothing to resume: one line, and the folder takes a new run
                assert len(lines) == 1, p.stderr
                p = subprocess.run([*cmd, "run", str(f), "-o", str(out), "-q", "--overwrite"], capture_output=True,
                                   text=True, timeout=600)
                assert p.returncode == 0, (kib, p.stderr)
        _assert_same_frames(out, ref, kib)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(second=st.sampled_from(["run", "overwrite", "resume", "info"]), delay=st.floats(0.0, 6.0))
def test_a_second_command_at_any_moment_never_damages_a_run_in_progress(tmp_path, second, delay):
    """A run into a folder, and ``delay`` seconds after it starts (start-up, frames
    or after its end) a second command on that folder: a run, a run with
    --overwrite, a resume or info.  The second either succeeds or is refused in one
    line (exit 2), never a traceback; the first completes, and the folder then
    holds a completed run with the frames of a run made alone, bit for bit."""
    import subprocess
    import tempfile
    import time

    # about 5 s: the second lands in the start-up (1.5 s), among the frames or after the end
    cmd, f, ref = _reference_run(tmp_path, particles__spacing=0.05, time__end=4.0, output__frames=160)
    out = Path(tempfile.mkdtemp(dir=tmp_path)) / "run"
    first = subprocess.Popen([*cmd, "run", str(f), "-o", str(out), "-q"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    args = {"run": ["run", str(f), "-o", str(out), "-q"], "overwrite": ["run", str(f), "-o", str(out), "-q",
                                                                         "--overwrite"],
            "resume": ["resume", str(out), "-q"], "info": ["info", str(out)]}[second]
    p = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=600)
    _, err = first.communicate(timeout=600)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert "Traceback" not in p.stderr + err, (second, delay, p.stderr, err)
    assert p.returncode == 0 or (p.returncode == 2 and len(lines) == 1), (second, delay, p.stderr)
    # the first is refused only where the second took the folder before it (a refusal, in one line)
    first_lines = [line for line in err.splitlines() if line.strip()]
    assert first.returncode == 0 or (first.returncode == 2 and len(first_lines) == 1), (second, delay, err)
    assert first.returncode == 0 or p.returncode == 0
    assert sphrun.load(out).status == "completed"
    _assert_same_frames(out, ref, (second, delay))
