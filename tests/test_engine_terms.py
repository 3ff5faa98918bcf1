"""The engine as a registry of terms: switches, parameters, arrays, the generated
variants and their cache key, and a term added through the registry
(density diffusion, Molteni & Colagrossi 2009) checked against its continuum limit."""

import importlib
import math
import re
import shutil
import sys
import typing
from dataclasses import asdict
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel

from sphrun import config as C
from sphrun.engine import build, switches, terms
from sphrun.engine.terms import PARAMS, SWITCHES, TERMS, Params, general_spec, pack_params, variant
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation, engine_inputs, engine_spec, scene_parameters

from conftest import cfg_of, scene

BODY = resources.files("sphrun.engine").joinpath("body.py").read_text()
SHARED = resources.files("sphrun.engine").joinpath("shared.py").read_text()  # the geometry module


def test_switches_module_is_the_general_build():
    consts = {k: getattr(switches, k) for k in dir(switches) if k.isupper() and k not in ("TAIT", "WENDLAND_C2")}
    assert consts == general_spec().constants()


def test_every_compile_time_switch_is_read_by_the_body():
    """A constant the body never reads would multiply the variants for nothing, and a
    runtime switch must not reach the body (or its geometry module) as a constant.
    FLOAT32 is read by the generator instead: it rewrites a float32 variant's text
    (test_a_float32_variant_is_the_body_with_its_literals_and_parameters_cast)."""
    for name in general_spec().constants():
        if name != "FLOAT32":
            assert re.search(rf"\b{name}\b(?! =[^=])", BODY), name
    for s in SWITCHES:
        if s.runtime:
            assert not re.search(rf"\b{s.name.upper()}\b", BODY + SHARED), s.name


def test_params_are_declared_once_and_each_read():
    names = [p.name for p in PARAMS]
    assert len(names) == len(set(names)) and Params._fields == tuple(names)
    readers = BODY + SHARED + resources.files("sphrun").joinpath("simulation.py").read_text()
    registry = resources.files("sphrun.engine").joinpath("terms.py").read_text()
    for p in PARAMS:  # read by the engine, by its driver, or by another parameter's derivation
        assert f"prm.{p.name}" in readers or f"params.{p.name}" in readers or f'v["{p.name}"]' in registry, p.name


def _schema_field(key: str):
    """The pydantic field behind a dotted config key (union members searched by name)."""
    models = [C.SceneConfig]
    info = None
    for part in key.split("."):
        found = []
        for m in models:
            if part in m.model_fields:
                info = m.model_fields[part]
                found += [a for a in _models_in(info.annotation)]
        if not found and part != key.split(".")[-1]:
            raise KeyError(key)
        models = found
    return info


def _models_in(ann):
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return [ann]
    return [m for a in typing.get_args(ann) for m in _models_in(a)]


@pytest.mark.parametrize("p", [p for p in PARAMS if p.key and not p.key.startswith("@")], ids=lambda p: p.name)
def test_parameter_bounds_agree_with_the_schema(p):
    """The registry's bounds are the schema's: one can never drift from the other."""
    info = _schema_field(p.key)
    meta = {type(m).__name__: m for m in info.metadata}
    lo = meta.get("Gt") or meta.get("Ge")
    if p.lo is None:
        assert lo is None, p.key
    else:
        assert lo is not None and float(getattr(lo, "gt", getattr(lo, "ge", None))) == p.lo, p.key
        assert ("Gt" in meta) == p.open, p.key
    assert (float(meta["Le"].le) if "Le" in meta else None) == p.hi, p.key


def test_packing_reads_config_keys_and_rejects_out_of_bounds_values():
    cfg = cfg_of(scene(2, physics__viscosity={"nu": 1e-3}, physics__artificial_viscosity={"alpha": 0.3, "beta": 0.0}))
    spec, prm, _ = engine_inputs(cfg, build_particles(cfg))
    h = 1.3 * 0.1
    assert prm.nu == 1e-3 and prm.alpha == 0.3 and prm.h == h and prm.support2 == (2 * h) ** 2
    assert prm.p0 == pytest.approx(1000.0 * 100.0 / 7.0) and prm.eta2 == (0.1 * h) ** 2
    assert prm.g_x == prm.g_y == 0.0 and prm.dt_max == 0.05 / 10.0
    bad = cfg.model_copy(deep=True)
    bad.physics.viscosity.nu = -1.0  # past the schema, e.g. a value set on a built config
    with pytest.raises(ValueError, match=r"nu \(physics.viscosity.nu\) = -1.0 is outside its bounds"):
        pack_params(spec, bad, {"h_max": h, "n_fluid": 100, "length": [3.0, 3.0, 0.0]})


def test_spec_terms_fields_and_bytes_follow_the_registry():
    cfg = cfg_of(scene(2, physics__gravity=[0.0, -9.81], physics__energy_equation=True))
    spec = engine_spec(cfg)
    assert spec.gravity and spec.energy and not spec.visc
    names = [t.name for t in TERMS if t.is_active(spec)]
    assert names == ["kernel", "continuity", "eos", "momentum", "artificial_viscosity", "energy", "gravity",
                     "integrator"]
    assert "internal_energy rate" in spec.fields() and "density rate" in spec.fields()
    assert spec.terms()[2] == ("eos: Tait stiff gas", "eq. 11", "p = p0 ((rho/rho0)^gamma - 1), p0 = rho0 c0^2/gamma, "
                               "c^2 = c0^2 (rho/rho0)^(gamma-1)")
    assert all(isinstance(v, str) for t in spec.terms() for v in t)
    wendland = engine_spec(cfg_of(scene(2, kernel={"kind": "wendland_c2", "hdx": 2.0})))
    assert wendland.terms()[0][:2] == ("kernel: Wendland C2", "Dehnen & Aly 2012")
    # bytes: 2 x state (x, v, a, rho, m, ids, cell, drho, E, dE) + scratch (p, c, vp, rhop, pr, nnb, order, Ep)
    # + list (xref, list starts and ends), in 2D float64
    assert terms.bytes_per_particle(spec) == 2 * (3 * 2 * 8 + 2 * 8 + 2 * 8 + 3 * 8) + (2 * 8 + 2 * 8 + 2 * 8
                                                                                    + 4 + 8 + 8) + 2 * 8 + 2 * 8


def test_runtime_switches_share_one_variant():
    """Gravity, scripted pushes and walls are runtime values: scenes with and without
    them load the same generated module (walls are told by the pre-drift positions,
    which only a scene with walls carries)."""
    plain = engine_spec(cfg_of(scene(2)))
    pushed = engine_spec(cfg_of(scene(2, physics__gravity=[0.0, -9.81], physics__external_forces=[
        {"lo": [0.0, 0.0], "hi": [0.5, 0.5], "t_end": 1.0, "acceleration": [1.0, 0.0]}],
        boundaries=[{"kind": "box", "lo": [-0.5, -0.5], "hi": [1.5, 1.5]}])))
    assert pushed.gravity and pushed.external and pushed.walls and not plain.gravity and not plain.walls
    assert variant(plain) == variant(pushed)
    assert build.engine_module(plain) is build.engine_module(pushed)  # generated and imported, not compiled yet
    assert pushed.carries("xo") and not plain.carries("xo")


def test_generated_source_sets_the_switches_in_place_of_the_marked_import():
    spec = engine_spec(cfg_of(scene(2)))
    src = build.variant_source(spec)
    assert build.MARK not in src and "from sphrun.engine.switches import" not in src
    assert "\nDIM = 2\n" in src and "\nSUMMATION = False\n" in src and "\nGRAVITY" not in src
    assert len(src.splitlines()) == len(BODY.splitlines()) - 1 + len(spec.header().splitlines())


def test_a_float32_variant_is_the_body_with_its_literals_and_parameters_cast():
    """run.precision = float32 gives a variant of its own, whose text is the float64
    variant's with every float literal of the compiled functions and every Params read
    cast to float32 (_R), but in the functions that keep float64 (time, dt, the
    observables' sums), in docstrings and comments, and for counts; its helpers
    (kernels, pair terms, EOS, nearest image, the pair separation) come from float32
    copies, generated the same way."""
    f64 = engine_spec(cfg_of(scene(2)))
    f32 = engine_spec(cfg_of(scene(2, run={"precision": "float32"})))
    assert f32.float32 and variant(f32) != variant(f64)
    a, b = build.variant_source(f64), build.variant_source(f32)
    assert "_R(" not in a and build.REAL32_IMPORT not in a
    assert b.count(build.REAL32_IMPORT) == 1
    assert "hinv = _R(1.0) / h" in b and "h = _R(prm.h)" in b and "nf = prm.n_fluid" in b
    # the same text once the casts are undone, but for the constant and the import
    undone = re.sub(r"_R\(([^()]*)\)", r"\1", b).replace(build.REAL32_IMPORT + "\n", "")
    assert undone.replace("FLOAT32 = True", "FLOAT32 = False") == a.replace(repr(asdict(f64)), repr(asdict(f32)))
    for name in ("next_dt", "limits"):  # the time step: float64 kept (build.FLOAT64_BODY)
        assert "_R(" not in b[b.index(f"def {name}("):].split("\n\n\n")[0], name
    mod = build.engine_module(f32)  # generated and imported, not compiled
    src = build.source_of(mod)
    *copies, geometry = build.needs(mod)
    assert len(copies) == len(build.REAL32_MODULES) and "_R(" in geometry[2]
    for name, _, text in copies:
        assert f"from {name} import" in src
        original = resources.files("sphrun.engine").joinpath(name.split("_")[2] + ".py").read_text()
        assert re.sub(r"_R\(([^()]*)\)", r"\1", text).replace(build.REAL32_IMPORT + "\n", "") == original


def test_variants_of_one_geometry_share_one_geometry_module():
    """The neighbour list, the sort and the kick and drift depend on the dimension and
    the periodic axes alone (sphrun.engine.shared): two variants of a 2D box with
    different terms take them from one generated geometry module, the same compiled
    functions, so they compile once for both; a periodic axis or another dimension
    gets a module of its own, with its switches in place of the marked import.
    (Generated and imported, not compiled.)"""
    plain = build.engine_module(engine_spec(cfg_of(scene(2))))
    diffused = build.engine_module(engine_spec(cfg_of(scene(2, physics={"density_diffusion": {"kind": "molteni", "delta": 0.1}}))))
    periodic = build.engine_module(engine_spec(cfg_of(scene(2, domain={"lo": [0.0, 0.0], "hi": [1.0, 1.0],
                                                                          "periodic": [True, False]}))))
    deep = build.engine_module(engine_spec(cfg_of(scene(3))))
    assert plain is not diffused and plain.DENSITY_DIFFUSION != diffused.DENSITY_DIFFUSION
    assert plain.build_list is diffused.build_list and plain._moved_apart is diffused._moved_apart
    assert plain._sort is diffused._sort and plain._step is diffused._step
    geometry = sys.modules[plain.build_list.py_func.__module__]
    assert geometry.__name__.startswith("sphrun_shared_") and geometry.__file__.startswith(str(build.cache_dir()))
    for other in (periodic, deep):
        assert other._moved_apart is not plain._moved_apart
    assert sys.modules[periodic._moved_apart.py_func.__module__].PERIODIC_X
    assert (geometry.DIM, sys.modules[deep._moved_apart.py_func.__module__].DIM) == (2, 3)
    src = build.geometry_source(engine_spec(cfg_of(scene(2))))
    assert build.GEOMETRY_MARK not in src and "from sphrun.engine.switches import" not in src
    assert "\nDIM = 2\nPERIODIC_X = False\n" in src and "SUMMATION" not in src
    assert [m[0] for m in build.needs(plain)] == [geometry.__name__]
    body = build.variant_source(engine_spec(cfg_of(scene(2))), geometry.__name__)
    assert f"from {geometry.__name__} import (" in body and "from sphrun.engine.shared import" not in body


def test_cache_key_hashes_every_engine_file_and_nothing_else(tmp_path, monkeypatch):
    """A docstring edit in any file of the engine package gives new engine modules;
    the key does not read files outside it."""
    src = Path(importlib.import_module("sphrun.engine").__file__).parent
    copy = tmp_path / "engine"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(build.resources, "files", lambda pkg: copy)
    before = build.package_digest()
    assert before == build.package_digest()
    (copy / "pairs.py").write_text((copy / "pairs.py").read_text().replace("Pair terms", "Pair terms:"))
    changed = build.package_digest()
    assert changed != before
    (copy / "notes.txt").write_text("not Python")
    assert build.package_digest() == changed


# --------------------------------------------------------- a term added through the registry
def _diffusion_scene(delta, amplitude=5.0, waves=2):
    """A periodic 2D lattice at rest whose density varies as rho0 + A sin(k x)."""
    k = 2 * math.pi * waves / 1.0
    block = {"kind": "lattice", "lo": [0.0, 0.0], "hi": [1.0, 0.2],
             "fields": {"density": f"1000 + {amplitude} * sin({k} * x)"}}
    return scene(2, domain={"lo": [0.0, 0.0], "hi": [1.0, 0.2], "periodic": [True, True]},
                 particles={"spacing": 0.01, "blocks": [block]},
                 physics={"artificial_viscosity": None, "density_diffusion": {"delta": delta}}), k


def _diffusion_rate_error(waves):
    """max |drho/dt - (-delta h c0 k^2 (rho - rho0))| / max |exact| at t = 0, and the sim."""
    data, k = _diffusion_scene(0.1, waves=waves)
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    want = -0.1 * sim.params.h * 10.0 * k * k * (sim.S.rho - 1000.0)
    return np.max(np.abs(sim.S.drho - want)) / np.max(np.abs(want)), sim


def test_density_diffusion_is_the_laplacian_of_the_density_and_conserves_volume():
    """Molteni & Colagrossi's term is delta h c0 times Brookshaw's SPH Laplacian of
    rho, so for rho = rho0 + A sin(kx) at rest drho/dt -> -delta h c0 k^2 (rho - rho0),
    with an error of second order in k h; being antisymmetric in i, j it leaves
    sum_i V_i drho_i/dt at round-off."""
    coarse, sim = _diffusion_rate_error(4)  # 25 spacings per wavelength
    fine, _ = _diffusion_rate_error(2)
    # bound: the eta^2 = (0.1 h)^2 regulariser alone changes the nearest pairs' weight by
    # eta^2 / dx^2 = (0.1 hdx)^2 = 1.7 %; the operator's own error is second order in k h
    assert fine < (0.1 * 1.3) ** 2
    assert 3.0 < coarse / fine < 5.0  # halving k h divides the error by 4
    assert sim.spec.density_diffusion == terms.DIFFUSION_MOLTENI
    vol = sim.S.m / sim.S.rho
    assert abs(np.sum(vol * sim.S.drho)) < 1e-12 * np.sum(np.abs(vol * sim.S.drho))
    assert any("density diffusion" in t for t in sim.spec.active_terms())


def test_density_diffusion_at_delta_zero_changes_nothing():
    data, _ = _diffusion_scene(0.0)
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    assert np.all(sim.S.drho == 0.0)  # at rest: no continuity rate, and no diffusion at delta = 0


def test_density_diffusion_needs_continuity_and_a_tait_fluid():
    from sphrun.errors import ConfigError

    with pytest.raises(ConfigError, match="physics.density_diffusion: needs physics.density: continuity"):
        cfg_of(scene(2, physics__density="summation", physics__density_diffusion={"delta": 0.1}))
    with pytest.raises(ConfigError, match=r"physics.density_diffusion.delta: must be <= 1"):
        cfg_of(scene(2, physics__density_diffusion={"delta": 2.0}))


def test_the_engine_package_imports_only_itself():
    """sphrun.engine depends on nothing else of sphrun (its __init__ forwards the driver's
    names lazily, inside a function), so what numba compiles is all under one key."""
    import ast

    root = Path(importlib.import_module("sphrun.engine").__file__).parent
    for path in sorted(root.glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in tree.body:  # module level only
            if isinstance(node, ast.ImportFrom):
                mod = node.module or ""
                ok = node.level == 1 or mod.startswith("sphrun.engine") or not mod.startswith("sphrun")
                assert ok and node.level <= 1, f"{path.name}: from {'.' * node.level}{mod} import ..."
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("sphrun") and not a.name.startswith("sphrun.engine")
                               for a in node.names), path.name


def test_explain_lists_each_active_terms_parameters_from_the_registry(tmp_path):
    import subprocess
    import sys

    from conftest import write_yaml

    data = scene(2, physics__viscosity={"nu": 1e-3}, physics__gravity=[0.0, -9.81])
    rows = scene_parameters(cfg_of(data), engine_spec(cfg_of(data)))
    assert ("viscosity", "physics.viscosity.nu", 1e-3, "m^2/s") in rows
    assert ("gravity", "physics.gravity", [0.0, -9.81], "m/s^2") in rows
    assert not any(term == "buoyancy" for term, *_ in rows)  # inactive terms list nothing
    gas = scene(1, material={"eos": {"kind": "ideal_gas", "gamma": 1.4}, "energy": 1.0},
                physics__energy_equation=True)
    assert not any(key == "material.eos.c0" for _, key, *_ in scene_parameters(cfg_of(gas), engine_spec(cfg_of(gas))))
    path = write_yaml(tmp_path / "s.yaml", data)
    out = subprocess.run([sys.executable, "-m", "sphrun.cli", "explain", str(path)], capture_output=True, text=True)
    assert out.returncode == 0
    assert "  viscosity                physics.viscosity.nu = 0.001 m^2/s" in out.stdout
