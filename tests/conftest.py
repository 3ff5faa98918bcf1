"""Shared helpers: small scenes built as dicts, validated through the real schema;
the suite's share of the cores when pytest-xdist runs it on several workers."""

from __future__ import annotations

import copy
import os
import tempfile
from pathlib import Path

import pytest
import yaml

from sphrun.config import parse_config, set_dotted

ROOT = Path(__file__).resolve().parents[1]


def scene(dim: int = 2, **overrides):
    """A small Tait scene: a lattice block at rest in a large, open domain."""
    lo = [0.0] * dim
    hi = [1.0] * dim
    data = {
        "name": "test",
        "dimension": dim,
        "seed": 3,
        "domain": {"lo": [-1.0] * dim, "hi": [2.0] * dim},
        "particles": {"spacing": 0.1, "blocks": [{"kind": "lattice", "lo": lo, "hi": hi}]},
        "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 10.0, "gamma": 7.0}},
        "time": {"end": 0.05},
        "output": {"frames": 2},
    }
    for key, value in overrides.items():
        set_dotted(data, key.replace("__", "."), copy.deepcopy(value))
    return data


def funnel_scene(frames: int = 2):
    """2D under gravity: the test block below a funnel (two slanted walls) and above a
    floor of boundary particles (ids after the fluid's)."""
    data = scene(2, particles__spacing=0.1, physics={"gravity": [0.0, -9.81]}, time__end=0.01,
                 output__frames=frames,
                 boundaries=[{"kind": "funnel", "axis": [0.5], "top": 1.8, "bottom": 1.3, "top_half_width": 0.6,
                              "bottom_half_width": 0.2}])
    data["particles"]["blocks"].append({"kind": "lattice", "lo": [-0.3, -0.3], "hi": [1.0, -0.05],
                                        "boundary": True})
    return data


def cfg_of(data):
    return parse_config(copy.deepcopy(data), "<test>")


def source_module(tmp_path: Path, name: str, source: str):
    """(module, source): ``source`` written to ``tmp_path/<name>.py`` and loaded as
    the engine's generated modules are (registered in sys.modules, its code's file
    that path, so numba caches its functions in a __pycache__ beside it)."""
    import importlib.util
    import sys

    path = tmp_path / f"{name}.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    exec(compile(source, str(path), "exec"), mod.__dict__)
    return mod, source


def write_yaml(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def tmp_results(tmp_path):
    return tmp_path / "results"


def wait_for_frames(h5: Path, frames: int, timeout: float = 300.0) -> None:
    """Poll a trajectory another process is writing until it holds ``frames`` frames."""
    import time

    import h5py

    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            with h5py.File(h5, "r", locking=False) as f:
                if f["particles/fluid/position/value"].shape[0] >= frames:
                    return
        except (OSError, KeyError):
            pass
        time.sleep(0.01)
    raise TimeoutError(f"{h5}: fewer than {frames} frames after {timeout} s")


#: tests marked slow from here, so that their files stay as they are (the resume tests
#: are the reference for bit-for-bit resumes): they kill and restart sphrun processes
SLOW_ELSEWHERE = ("test_resume.py::test_sigkill_then_resume_is_bit_for_bit",
                  "test_resume.py::test_sigterm_then_cli_resume")


def pytest_collection_modifyitems(items):
    for item in items:
        if item.nodeid.split("/")[-1] in SLOW_ELSEWHERE:
            item.add_marker(pytest.mark.slow)


# -- several workers (pytest-xdist) --------------------------------------------------
@pytest.hookimpl(optionalhook=True)  # (pytest-xdist's hook: the suite also runs without it)
def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker a core, at most four (each compiles engine variants,
    a few hundred MiB apiece, and a variant another worker is compiling waits for it)."""
    return max(1, min(4, len(os.sched_getaffinity(0))))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Under pytest-xdist each test, from its fixtures' set-up to their teardown,
    holds a shared lock of the run, and a ``quiet`` test the exclusive one: it
    starts when the other workers' tests have ended, and theirs wait until it has.
    A turnstile taken before either keeps a waiting quiet test from being overtaken."""
    workerinput = getattr(item.config, "workerinput", None)
    if workerinput is None:
        yield
        return
    import fcntl

    factory = getattr(item.config, "_tmp_path_factory", None)   # the run's folder, shared by its workers
    root = factory.getbasetemp().parent if factory is not None else Path(tempfile.gettempdir())
    stem = root / f"sphrun-tests-{workerinput['testrunuid']}"
    quiet = item.get_closest_marker("quiet") is not None
    gate = os.open(f"{stem}.gate", os.O_RDWR | os.O_CREAT, 0o600)
    share = os.open(f"{stem}.cores", os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(gate, fcntl.LOCK_EX)
        fcntl.flock(share, fcntl.LOCK_EX if quiet else fcntl.LOCK_SH)
        if not quiet:
            fcntl.flock(gate, fcntl.LOCK_UN)
        yield
    finally:
        os.close(share)
        os.close(gate)
