"""Specialised engines: a term that is off costs nothing and changes nothing.

A scene run with a term switched off must give the same numbers, bit for bit,
as the general build with that term on at a neutral value (viscosity nu = 0,
buoyancy beta = 0, a push of zero, the energy equation of a Tait fluid, AV with
alpha = beta = 0), and must carry fewer arrays.
"""

import numpy as np
import pytest

from sphrun.engine import Simulation, bytes_per_particle
from sphrun.scenes import build_particles

from conftest import cfg_of, scene

NEUTRAL = {
    "physics__energy_equation": True,
    "physics__viscosity": {"nu": 0.0},
    "physics__buoyancy": {"beta": 0.0, "T0": 293.15},
    "physics__external_forces": [{"lo": [0.0, 0.0], "hi": [0.5, 0.5], "t_end": 1.0, "acceleration": [0.0, 0.0]}],
}


def _base(**kw):
    return scene(2, particles__blocks__0__perturb={"pressure": 0.02, "velocity": 0.2}, material__energy=10.0,
                 physics__gravity=[0.0, -9.81],
                 boundaries=[{"kind": "box", "lo": [-1.0, -1.0], "hi": [2.0, 2.0]}],
                 time__end=0.05, **kw)


def _run(data, steps=60):
    cfg = cfg_of(data)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    while sim.step < steps:
        rep = sim.advance(1e9, steps - sim.step)
        assert rep.status == 0
    return sim


@pytest.mark.parametrize("av", [True, False])
def test_specialised_equals_general_with_neutral_terms(av):
    minimal = _base(physics__artificial_viscosity={"alpha": 0.5, "beta": 1.0} if av else None)
    general = _base(physics__artificial_viscosity={"alpha": 0.5, "beta": 1.0} if av else {"alpha": 0.0, "beta": 0.0},
                    **NEUTRAL)
    a, b = _run(minimal), _run(general)
    assert not a.spec.energy and not a.spec.visc and not a.spec.buoyancy and not a.spec.external
    assert b.spec.energy and b.spec.visc and b.spec.buoyancy and b.spec.external and b.spec.av
    assert a.time == b.time
    for name in ("position", "velocity", "density", "pressure"):
        assert np.array_equal(a.field(name), b.field(name)), name


def test_memory_follows_the_terms():
    minimal = _run(_base(physics__artificial_viscosity=None, physics__density="summation"), steps=1)
    general = _run(_base(**NEUTRAL), steps=1)
    for sim in (minimal, general):  # the arrays the terms need, plus the neighbour list as allocated
        assert sim.nbytes_per_particle() == pytest.approx(bytes_per_particle(sim.spec) + 4 * sim.nb.size / sim.n)
    assert bytes_per_particle(minimal.spec) < bytes_per_particle(general.spec)
    # no energy, rate or predicted-velocity arrays where no term needs them
    S = minimal.S
    assert S.E.size == 0 and S.dE.size == 0 and S.drho.size == 0 and S.T.size == 0
    assert S.al.size == 0 and S.dal.size == 0  # the viscosity switch's alpha: off
    assert minimal.K[1].size == 0  # predicted velocity: unused without AV/continuity/energy/viscosity
    assert "internal_energy" not in minimal.frame_fields()
    assert "internal_energy" in general.frame_fields() and "temperature" in general.frame_fields()


def test_output_lists_only_active_terms(tmp_path):
    import sphrun

    res = sphrun.run(cfg_of(_base(physics__artificial_viscosity=None)), tmp_path / "m", max_steps=2)
    tr = sphrun.load(tmp_path / "m")
    assert any("continuity" in t for t in tr.terms) and any("gravity" in t for t in tr.terms)
    assert not any("viscosity" in t for t in tr.terms)
    assert "internal_energy" not in tr.fields and "temperature" not in tr.fields
    assert res.status == "stopped"


def test_float32_build_halves_the_arrays_and_tracks_float64():
    """run.precision = float32: every real per-particle array is float32, the bytes per
    particle follow, and 60 steps stay within float32 rounding of the float64 run."""
    f64 = _run(_base(**NEUTRAL))
    f32 = _run(_base(run={"precision": "float32"}, **NEUTRAL))
    assert f32.spec.float32 and not f64.spec.float32
    reals = [a for a in (*f32.S, *f32.K[:7]) if a.dtype.kind == "f"]
    assert reals and all(a.dtype == np.float32 for a in reals)
    assert f32.nbytes_per_particle() == pytest.approx(bytes_per_particle(f32.spec) + 4 * f32.nb.size / f32.n)
    assert bytes_per_particle(f32.spec) < 0.65 * bytes_per_particle(f64.spec)  # the list is int32 in both
    assert f32.obs.dtype == np.float64 and f32.prm.dtype == np.float64
    # the trajectories part by rounding only: positions within 1e-5 of the box size
    dx = np.abs(f32.field("position").astype(np.float64) - f64.field("position"))
    assert dx.max() < 1e-5 * 3.0
    rho = f32.field("density").astype(np.float64)
    np.testing.assert_allclose(rho, f64.field("density"), rtol=1e-4)


def _float64_values(fn, *args):
    """The float64 values numba types in compiled function ``fn`` for these
    arguments (compiled afresh, so the types are at hand), leaving out literals
    (cast where they are used), Params reads (cast where they are read) and
    reads of the float64 arrays given (compared, not computed with)."""
    from numba import njit, typeof
    from numba.core import types

    d = njit(**{k: v for k, v in fn.targetoptions.items() if k != "nopython"})(fn.py_func)
    sig = tuple(typeof(a) for a in args)
    d.compile(sig)
    typemap = d.overloads[sig].type_annotation.typemap
    skip = ("const", "load_attr", "binary_subscr")
    return sorted(k for k, v in typemap.items() if v == types.float64 and not any(s in k for s in skip))


def test_float32_pair_loops_compute_in_float32():
    """A float32 variant computes its pair loops in float32 (sphrun.engine.build.real32_source):
    numba types no float64 value in the density sum, the equation of state and the rates
    loop but time, dt and the fluid-particle count, with every term of the scene on
    (summation, energy, AV, viscosity, buoyancy, gravity, a push, walls).  A single
    float64 literal or parameter would make its whole expression float64."""
    sim = _run(_base(run={"precision": "float32"}, physics__density="summation",
                     physics__artificial_viscosity={"alpha": 0.5, "beta": 1.0}, **NEUTRAL), steps=2)
    M, S, K, W, X, prm = sim.engine, sim.S, sim.K, sim.W, sim.X, sim.params
    walls = (W.mirror_point, W.mirror_normal, W.image_map, W.image_shift, W.image_walls)
    assert _float64_values(M._summation_density, S.x, S.m, K.rhop, K.hk, K.Ep, K.p, K.pr, sim.ns, sim.nb,
                           *walls, prm) == []
    assert _float64_values(M._equation_of_state, K.rhop, K.Ep, K.p, K.c, K.pr, K.om, prm) == []
    found = _float64_values(M._rates, S.x, K.vp, K.rhop, K.Ep, S.T, S.m, S.ids, K.pr, K.ze, K.p, K.c, K.hk, sim.ns,
                            sim.nb, S.a, S.drho, S.dE, K.nnb, K.ab, K.gr, K.ds, K.bn, S.al, S.dal, K.dc,
                            X.lo, X.hi, X.t_start, X.t_end, X.acceleration, *walls, prm, 0.0, 1e-4)
    assert set(found) <= {"arg.t", "arg.dt", "t", "dt", "nf"}, found
    assert "dt" in found  # the check sees float64 where there is some
