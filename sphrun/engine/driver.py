"""The stepping loop compiled once for a geometry, with a variant's parts passed as function pointers.

``advance`` (:mod:`sphrun.engine.shared`, in each geometry module) takes the
steps.  What in a step depends on the variant's terms is four compiled
functions of the variant module (:mod:`sphrun.engine.body`), which advance
receives as arguments of numba's ``FunctionType`` and calls through their
addresses:

- ``evaluate(S, K, G, W, X, ns, nb, prm, counters, t, dt)``: predict, density,
  EOS and rates (step 4);
- ``observed(S, K, G, prm, obs, row) -> (status, particle, |a|max)``: the
  observables and the checks (step 6);
- ``normals(x, m, ids, bn, ns, nb, prm)``: the boundary particles' normals
  after a list build;
- ``limits(prm, counters, umax, cmax, amax) -> (dt, limit, h)``: the next dt,
  its limit and the h of the Courant number.

advance's machine code then does not depend on the variant: compiled with
these function types and the state's types it is cached once, and every
variant of the geometry (and precision, which changes the state's types)
loads it.  A new variant compiles its parts and its kernels only.  The
signatures are built here from the values a run passes (numba types of the
state), the same in the process that compiles (sphrun.precompile) and in
every process that loads.
"""

from __future__ import annotations

from types import ModuleType

from numba import njit, typeof, types

from .jit import parallel_runtime

#: the variant module's functions advance calls, in the order of its last arguments
PARTS = ("evaluate", "observed", "normals", "limits")

#: the order in which a variant's functions are compiled, by two processes at
#: once, each taking the first it may start (:data:`AFTER`) as it finishes one
#: (sphrun.precompile).  advance's compile compiles the kernels it calls in the
#: order it meets them; ``warm``, typed in the other process, compiles the ones
#: advance meets last, so that advance finds those in the cache.  Where the other
#: process is late, advance compiles them itself: the same code, later.
#: evaluate's kernels are compiled the same way, by ``warm_rates`` (the rates'
#: pair loop, the largest) and ``warm_kernels`` (the others), and evaluate after
#: both, so that a second variant of a geometry (advance in the cache) compiles
#: them two at a time, then observed beside evaluate's own compile.  What each
#: took (the funnel from an empty cache, 2 cores, ``benchmarks/compile_time.py
#: --timeline``): advance 13.8 s, with the kernels it compiles, beside warm
#: 6.4 s, warm_rates 3.4 s, warm_kernels 0.9 s, evaluate 2.4 s, observed 3.9 s,
#: the others under 0.5 s; with summation density as a second variant,
#: warm_rates 3.6 s beside warm_kernels 2.9 s, then evaluate 2.1 s beside
#: observed 3.3 s.
ORDER = ("advance", "warm", "warm_rates", "warm_kernels", "observed", "evaluate", "normals", "limits")

#: name -> the functions of :data:`ORDER` whose compile must be done before its
#: own starts: evaluate loads the kernels the warm functions compiled, rather
#: than compiling them again beside them
AFTER = {"evaluate": ("warm_rates", "warm_kernels")}

#: the warm functions, typed and not compiled (sphrun.engine.jit.type_calls), and
#: the function of :data:`ORDER` whose kernels each compiles: a run needs one
#: where that function is not in the cache
WARMS = {"warm": "advance", "warm_rates": "evaluate", "warm_kernels": "evaluate"}

_dispatchers: dict = {}


def part_signatures(S, K, G, W, X, ns, nb, prm, counters, obs) -> dict:
    """The numba signature of each of :data:`PARTS` for a run's state."""
    f8, i8 = types.float64, types.int64
    tS, tK, tG, tW, tX = (typeof(v) for v in (S, K, G, W, X))
    tns, tnb, tprm, tc = typeof(ns), typeof(nb), typeof(prm), typeof(counters)
    return {
        "evaluate": types.none(tS, tK, tG, tW, tX, tns, tnb, tprm, tc, f8, f8),
        "observed": types.Tuple((i8, i8, f8))(tS, tK, tG, tprm, typeof(obs), i8),
        "normals": types.none(typeof(S.x), typeof(S.m), typeof(S.ids), typeof(K.bn), tns, tnb, tprm),
        "limits": types.Tuple((f8, i8, f8))(tprm, tc, f8, f8, f8),
    }


def advance_signature(args: tuple, parts: dict):
    """advance's signature: ``args`` its values before the parts (S, B, K, G, W, X,
    ns, nb, xref, relist, prm, counters, t_stop, max_steps, obs, wrn, first), then
    the parts' function types; it returns (steps, status, particle, nb)."""
    i8 = types.int64
    ret = types.Tuple((i8, i8, i8, typeof(args[7])))
    return ret(*(typeof(a) for a in args), *(types.FunctionType(parts[p]) for p in PARTS))


def signatures(module: ModuleType, args: tuple) -> dict:
    """name -> signature of every function of the variant ``module`` a run with
    advance's arguments ``args`` (as :func:`advance_signature`) compiles: its
    parts, advance and warm (both the geometry module's, read through the
    variant module), and warm_rates and warm_kernels (the warm functions are
    typed, never compiled nor run: :data:`WARMS`), in :data:`ORDER`."""
    S, B, K, G, W, X, ns, nb, xref, _, prm, counters, _, _, obs, _, _ = args
    parts = part_signatures(S, K, G, W, X, ns, nb, prm, counters, obs)
    sigs = {**parts, "advance": advance_signature(args, parts),
            "warm": types.none(typeof(S), typeof(B), typeof(G), typeof(xref), typeof(prm)),
            "warm_rates": parts["evaluate"], "warm_kernels": parts["evaluate"]}
    return {name: sigs[name] for name in ORDER}


def stepper(module: ModuleType, sigs: dict):
    """(advance, parts): advance for exactly ``sigs["advance"]`` (a dispatcher of
    that one signature, which checks the arguments' types and converts the parts
    to their function types; from numba's cache where a process compiled it)
    and the variant's parts, each compiled for its signature."""
    parallel_runtime()   # before their cached code is loaded (sphrun.engine.jit.parallel_runtime)
    parts = []
    for name in PARTS:
        fn = getattr(module, name)
        fn.compile(sigs[name])
        parts.append(fn)
    geometry = module.advance.py_func
    key = (geometry.__module__, id(geometry), sigs["advance"])
    adv = _dispatchers.get(key)
    if adv is None:
        adv = _dispatchers[key] = njit(sigs["advance"], cache=True)(geometry)
    return adv, tuple(parts)
