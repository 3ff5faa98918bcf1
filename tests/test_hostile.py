"""Hostile input: every bad config, path or environment gets one clear line and
exit code 2 (or a clean run), never a traceback or a partial file passed off."""

import copy
import errno
import math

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
