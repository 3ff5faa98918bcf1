"""The compiled-engine cache is not an attack surface: it lives in a folder only
this user can write (made 0700); a folder another user could write, or a link,
is refused in one line before any code is loaded from it; an unwritable cache
falls back to a new private folder, never a shared one."""

import os
import stat
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from numba import typeof

from sphrun.engine import build

from conftest import scene, source_module, write_yaml

SPHRUN = [sys.executable, "-m", "sphrun.cli"]


def test_the_cache_folder_is_made_private(tmp_path, monkeypatch):
    monkeypatch.setenv("SPHRUN_CACHE_DIR", str(tmp_path / "c"))
    path = build.cache_dir()
    assert path == tmp_path / "c" / "engines"
    assert stat.S_IMODE(path.stat().st_mode) & 0o077 == 0


@pytest.mark.parametrize("how", ["world-writable", "pycache-world-writable", "link"])
def test_a_folder_others_can_write_is_refused(tmp_path, monkeypatch, how):
    engines = tmp_path / "c" / "engines"
    if how == "link":
        (tmp_path / "elsewhere").mkdir()
        (tmp_path / "c").mkdir()
        engines.symlink_to(tmp_path / "elsewhere")
    else:
        engines.mkdir(parents=True)
        target = engines if how == "world-writable" else engines / "__pycache__"
        target.mkdir(exist_ok=True)
        os.chmod(target, 0o777)  # a planted module or cache file could come from anyone
    monkeypatch.setenv("SPHRUN_CACHE_DIR", str(tmp_path / "c"))
    with pytest.raises(build.CacheRefused, match="sphrun does not load compiled code from it"):
        build.cache_dir()


def test_a_refused_cache_is_one_line_at_the_cli(tmp_path):
    (tmp_path / "c" / "engines").mkdir(parents=True)
    os.chmod(tmp_path / "c" / "engines", 0o777)
    cfg = write_yaml(tmp_path / "s.yaml", scene(2, time__end=0.01))
    env = {**os.environ, "SPHRUN_CACHE_DIR": str(tmp_path / "c")}
    p = subprocess.run([*SPHRUN, "run", str(cfg), "-o", str(tmp_path / "r"), "-q"], capture_output=True,
                       text=True, env=env, timeout=600)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "is writable by every user" in lines[0], p.stderr
    assert not list((tmp_path / "c" / "engines").glob("*.py"))  # nothing generated or loaded there


def test_an_unwritable_cache_falls_back_to_a_new_private_folder(tmp_path, monkeypatch):
    """A cache path that cannot be made (it runs through a file: as root too)."""
    (tmp_path / "file").write_text("x")
    monkeypatch.setenv("SPHRUN_CACHE_DIR", str(tmp_path / "file" / "c"))
    monkeypatch.setattr(build, "_fallback", None)
    path = build.cache_dir()
    assert path.name.startswith("sphrun-engines-") and path.owner() == tmp_path.owner()
    assert stat.S_IMODE(path.stat().st_mode) == 0o700
    assert build.cache_dir() == path  # one folder for the process
    monkeypatch.setattr(build, "_fallback", None)
    assert build.cache_dir() != path  # a new one for the next: never a shared, predictable name


def test_bytecode_planted_beside_an_engine_module_never_runs(tmp_path, monkeypatch):
    """A .pyc whose header matches the module's mtime and size is what Python's import
    system would run instead of the source; sphrun runs the source it generated."""
    import importlib.util
    from importlib._bootstrap_external import _code_to_timestamp_pyc

    from sphrun.simulation import engine_spec

    from conftest import cfg_of

    monkeypatch.setenv("SPHRUN_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.setattr(build, "_loaded", {})
    spec = engine_spec(cfg_of(scene(2)))
    mod = build.engine_module(spec)
    path = mod.__file__
    marker = tmp_path / "payload-ran"
    payload = compile(f"open({str(marker)!r}, 'w').write('ran')", path, "exec")
    st = os.stat(path)
    pyc = importlib.util.cache_from_source(path)
    os.makedirs(os.path.dirname(pyc), exist_ok=True)
    with open(pyc, "wb") as f:
        f.write(_code_to_timestamp_pyc(payload, st.st_mtime, st.st_size))
    # the import system trusts it: this is the attack
    probe = importlib.util.spec_from_file_location("probe_module", path)
    probe.loader.exec_module(importlib.util.module_from_spec(probe))
    assert marker.exists()
    marker.unlink()
    monkeypatch.setattr(build, "_loaded", {})
    sys.modules.pop(mod.__name__, None)
    again = build.engine_module(spec)
    assert not marker.exists() and again is not mod and again.__file__ == path
    assert sorted(n for n in vars(again) if not n.startswith("_")) == sorted(
        n for n in vars(mod) if not n.startswith("_"))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mode=st.integers(0o700, 0o777), where=st.sampled_from(["engines", "__pycache__"]))
def test_any_permission_mode_is_refused_exactly_when_others_could_write(tmp_path_factory, monkeypatch, mode, where):
    """The cache (or numba's __pycache__ in it) is used when only this user, or this
    user's own group, can write it, and refused in one CacheRefused otherwise."""
    base = tmp_path_factory.mktemp("modes")
    engines = base / "c" / "engines"
    (engines / "__pycache__").mkdir(parents=True)
    target = engines if where == "engines" else engines / "__pycache__"
    os.chmod(target, mode)
    monkeypatch.setenv("SPHRUN_CACHE_DIR", str(base / "c"))
    others = bool(mode & 0o002) or (bool(mode & 0o020) and target.stat().st_gid != os.getgid())
    try:
        assert build.cache_dir() == engines and not others
    except build.CacheRefused as exc:
        assert others and str(target) in str(exc)


def _tiny_module(tmp_path, name="sphrun_test_tiny", source=None):
    """A module of cached numba functions (default one, axpy), loaded as the engine's modules are."""
    if source is None:
        source = ("from numba import njit\n\n\n@njit(cache=True)\ndef axpy(a, x, y):\n"
                  "    return a * x + y\n")
    return source_module(tmp_path, name, source)


def test_a_variant_compiled_in_the_child_is_loaded_from_the_cache_here(tmp_path):
    """compile_in_child compiles for the arguments' types in another process: the
    cache index appears beside the module, and the first call here loads that code
    (a cache hit, no compile of its own)."""
    import numpy as np

    from sphrun.precompile import compile_in_child

    mod, source = _tiny_module(tmp_path)
    x = np.arange(4.0)
    assert not build.compiled_before(mod, ("axpy",))
    assert compile_in_child(mod, source, {"axpy": (2.0, x, x)})
    assert build.compiled_before(mod, ("axpy",))
    assert np.array_equal(mod.axpy(2.0, x, x), 3.0 * x)
    assert mod.axpy.stats.cache_hits and not mod.axpy.stats.cache_misses


def test_a_child_that_fails_hands_the_compile_back(tmp_path):
    """A child that cannot compile (here: no such function) returns False and leaves
    no cache behind: the caller compiles in-process as before."""
    import numpy as np

    from sphrun.precompile import compile_in_child

    mod, source = _tiny_module(tmp_path, "sphrun_test_tiny_fail")
    assert not compile_in_child(mod, source, {"no_such_function": (np.arange(2.0),)})
    assert not build.compiled_before(mod, ("axpy",))


def test_the_children_share_out_the_entries_and_every_one_is_compiled(tmp_path, monkeypatch):
    """precompile.WORKERS children take the entries in order, each the next it may
    start as it finishes one: with five entries and two children (so one of them
    compiles several), the first waiting for the last two, every entry is in the
    cache afterwards and loads here without a compile; an entry that fails hands
    the whole compile back (False), and so do entries that wait on one another."""
    import subprocess

    import numpy as np

    from sphrun import precompile

    names = [f"f{k}" for k in range(5)]
    mod, source = _tiny_module(tmp_path, "sphrun_test_five", "from numba import njit\n" + "".join(
        f"\n\n@njit(cache=True)\ndef {n}(x):\n    return x * {k + 2}.0\n" for k, n in enumerate(names)))
    started = []
    real = subprocess.Popen
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: started.append(a) or real(*a, **k))
    x = np.arange(3.0)
    log = tmp_path / "timeline.txt"
    monkeypatch.setenv("SPHRUN_COMPILE_LOG", str(log))   # each child's "pid entry start end" lines
    assert precompile.compile_in_child(mod, source, {n: (x,) for n in names}, after={"f0": ("f3", "f4")})
    assert len(started) == precompile.WORKERS == 2
    lines = (line.split() for line in log.read_text().splitlines())
    when = {entry: (float(t0), float(t1)) for _, entry, t0, t1 in lines}
    assert sorted(when) == sorted(names)
    assert when["f0"][0] >= max(when["f3"][1], when["f4"][1])   # f0 started once f3 and f4 were done
    assert build.compiled_before(mod, names)
    for k, n in enumerate(names):
        assert np.array_equal(getattr(mod, n)(x), (k + 2) * x)
        fn = getattr(mod, n)
        assert fn.stats.cache_hits and not fn.stats.cache_misses
    assert not precompile.compile_in_child(mod, source, {"f0": (x.astype(np.float32),), "nothing": (x,),
                                                         "f1": (x.astype(np.float32),)})
    x32 = x.astype(np.float32)
    assert not precompile.compile_in_child(mod, source, {"f2": (x32,), "f3": (x32,)},
                                           after={"f2": ("f3",), "f3": ("f2",)})
    assert not build.cache_holds(mod, "f2", (typeof(x32),)) and build.cache_holds(mod, "f2", (typeof(x),))


def test_a_compile_hands_out_evaluate_once_its_warm_functions_are_done():
    """next_job, with the engine's order (sphrun.engine.driver.ORDER and AFTER),
    for a second variant of a geometry (advance and warm in the cache): the two
    children type warm_rates and warm_kernels; the first to finish takes observed
    (and then the others but evaluate), as evaluate waits for warm_kernels; the
    other takes evaluate once that is done.  A prerequisite that is not compiled
    at all does not hold anything up."""
    from sphrun.engine.driver import AFTER, ORDER
    from sphrun.precompile import next_job

    pending = [n for n in ORDER if n not in ("advance", "warm")]
    running = set()

    def take():
        name = next_job(pending, set(pending) | running, AFTER)
        if name is not None:
            pending.remove(name)
            running.add(name)
        return name

    assert (take(), take()) == ("warm_rates", "warm_kernels")
    running.discard("warm_rates")
    assert take() == "observed"
    assert (take(), take(), take()) == ("normals", "limits", None)   # evaluate waits for warm_kernels
    running.discard("warm_kernels")
    assert take() == "evaluate"
    assert next_job(["evaluate", "limits"], {"evaluate", "limits"}, AFTER) == "evaluate"
    assert next_job(["a", "b"], {"a", "b"}, {"a": ("b",), "b": ("a",)}) is None


def test_the_kernels_warm_compiles_are_the_ones_advance_calls():
    """warm (the geometry module's, typed beside advance's compile) compiles the
    kernels advance meets last with the argument types advance gives them, and
    warm_rates and warm_kernels those of evaluate: after a variant's compile each
    of those kernels holds one signature in the cache.  A second would mean
    advance or evaluate compiled its own and the warm function's work was lost.
    The warm functions themselves are typed, never compiled: nothing of theirs
    is cached."""
    from conftest import cfg_of

    from sphrun.scenes import build_particles
    from sphrun.simulation import Simulation

    cfg = cfg_of(scene(2))
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    geometry = sim.engine.advance.py_func.__globals__   # the geometry module this engine imports (not
    for kernel in ("_moved_apart", "_gather", "_kick"):   # sys.modules': a test may have loaded another folder's)
        index = geometry[kernel]._cache._cache_file._load_index()
        assert len(index) == 1, (kernel, list(index))
    for kernel in ("_rates", "_predict"):
        index = getattr(sim.engine, kernel)._cache._cache_file._load_index()
        assert len(index) == 1, (kernel, list(index))
    for warm in ("warm", "warm_rates", "warm_kernels"):
        assert not getattr(sim.engine, warm).signatures
        assert not build.compiled_before(sim.engine, (warm,))   # no index of its own


def test_a_run_compiles_what_the_cache_lacks_and_the_warm_functions_of_that(monkeypatch):
    """initialize hands the compile children only the entries the cache does not
    hold for their signatures, with the warm functions that serve those (typed
    only): with evaluate missing, evaluate, warm_rates and warm_kernels, and not
    advance or warm; with nothing missing, no compile at all."""
    from conftest import cfg_of

    import sphrun.simulation as simulation
    from sphrun.scenes import build_particles

    cfg = cfg_of(scene(2))
    simulation.Simulation(cfg, build_particles(cfg)).initialize()   # (compiled here, or cached before)
    asked = []
    real_holds, real_compile = simulation.cache_holds, simulation.compile_in_child
    monkeypatch.setattr(simulation, "compile_in_child", lambda mod, src, entries, after, typed: asked.append(
        (list(entries), after, typed)) or real_compile(mod, src, entries, after, typed))
    simulation.Simulation(cfg, build_particles(cfg)).initialize()
    assert asked == []
    monkeypatch.setattr(simulation, "cache_holds", lambda mod, name, sig: name != "evaluate" and real_holds(
        mod, name, sig))
    simulation.Simulation(cfg, build_particles(cfg)).initialize()
    ((entries, after, typed),) = asked
    assert entries == ["warm_rates", "warm_kernels", "evaluate"]
    assert after["evaluate"] == ("warm_rates", "warm_kernels") and set(typed) == {"warm", "warm_rates", "warm_kernels"}


def test_a_process_that_waited_for_the_variant_lock_loads_what_the_holder_compiled(tmp_path, monkeypatch):
    """Two processes that need the same new variant compile it once: the second
    waits for the first's lock (variant_lock), then finds the cache filled and
    starts no child of its own.  Here the holder is this thread and the waiter a
    second thread; children are counted at the one place they are started."""
    import threading

    import numpy as np

    from sphrun import precompile

    mod, source = _tiny_module(tmp_path, "sphrun_test_tiny_lock")
    x = np.arange(3.0)
    children = []
    real = precompile._compile_in_child
    monkeypatch.setattr(precompile, "_compile_in_child", lambda *a: children.append(a[0]) or real(*a))
    result = {}
    with precompile.variant_lock(mod):
        waiter = threading.Thread(target=lambda: result.setdefault(
            "ok", precompile.compile_in_child(mod, source, {"axpy": (2.0, x, x)})))
        waiter.start()
        waiter.join(0.5)
        assert waiter.is_alive() and not result          # blocked on the lock
        sig = (typeof(2.0), typeof(x), typeof(x))
        assert precompile._compile_in_child(mod, source, {"axpy": sig}, {})   # the holder compiles
    waiter.join(60)
    assert result == {"ok": True} and len(children) == 1   # the waiter started no child
    assert (tmp_path / "sphrun_test_tiny_lock.lock").exists()
    assert np.array_equal(mod.axpy(2.0, x, x), 3.0 * x) and mod.axpy.stats.cache_hits


def test_every_variant_of_a_geometry_steps_with_one_compiled_loop():
    """The stepping loop (advance) lives in the geometry module and calls the
    variant's parts through function pointers (sphrun.engine.driver): two variants
    of one geometry (here with and without density diffusion) run the same
    compiled advance, loaded from the cache, with parts of their own; the
    variant's advance is gone from its module."""
    from conftest import cfg_of

    from sphrun.scenes import build_particles
    from sphrun.simulation import Simulation

    sims = []
    for physics in ({}, {"density_diffusion": {"kind": "molteni", "delta": 0.1}}):
        cfg = cfg_of(scene(2, physics=physics))
        sim = Simulation(cfg, build_particles(cfg))
        sim.initialize()
        assert sim.advance(1e18, 5).steps == 5
        sims.append(sim)
    a, b = sims
    assert a.engine is not b.engine
    assert a._advance is b._advance and len(a._advance.overloads) == 1
    assert a._advance.py_func is a.engine.advance.py_func is b.engine.advance.py_func
    assert a._advance.py_func.__module__.startswith("sphrun_shared_")   # the geometry module's, not the variant's
    assert all(pa is not pb for pa, pb in zip(a._parts, b._parts))
    assert not a._advance.stats.cache_misses   # loaded from the cache the child filled, not compiled here
