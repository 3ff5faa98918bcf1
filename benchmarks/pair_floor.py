"""The floor of the engine's pair loop on this CPU: what gathering the neighbours' values costs alone.

    python benchmarks/pair_floor.py [--dim 2] [--rounds 3] [--calls 60]

On the block of 10^5 particles at rest (``sphrun bench``'s, its Verlet list
from the engine), the best of 60 calls of each, made in turn, ns per particle (all threads):

- ``gathers``: a loop over each particle's list that only reads the values the
  rates loop reads of a neighbour (x and the predicted velocity, density,
  pressure, sound speed and mass: 8 in 2D, 10 in 3D) and sums them;
- ``+ sqrt + div``: the same plus the pair's square root and two divisions
  (the distance, 1/r and one reciprocal for the viscosity);
- ``rates``: the engine's own rates loop on the same list (``_rates``);
- ``step``: a whole step of the engine.

Both loops are compiled as the engine's pair loops are (parallel, unsigned
list entries, the fast-math flags reassoc, contract and nsz), so LLVM
vectorises them four pairs at a time with the neighbours' values loaded one
by one (AVX2 here; no AVX-512).  ``step - rates`` is what the rest of a step
costs; a step cannot be cheaper than that plus ``gathers``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit, prange

from sphrun import bench as B
from sphrun.config import parse_config
from sphrun.engine.jit import from_python
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation

PAIR_MATH = {"reassoc", "contract", "nsz"}


@njit(parallel=True, fastmath=PAIR_MATH, cache=True)
def gathers(x, vp, rho, pr, c, m, ns, nb, out):
    """Sum of the values a pair reads of its neighbour j, over i's list."""
    half = ns.shape[0] // 2
    dim = x.shape[1]
    for i in prange(x.shape[0]):
        s0 = 0.0
        s1 = 0.0
        for k in range(ns[i], ns[half + i]):
            j = np.uint32(nb[k])
            if dim == 2:
                s0 += x[j, 0] + x[j, 1] + vp[j, 0] + vp[j, 1]
            else:
                s0 += x[j, 0] + x[j, 1] + x[j, 2] + vp[j, 0] + vp[j, 1] + vp[j, 2]
            s1 += rho[j] + pr[j] + c[j] + m[j]
        out[i, 0] = s0
        out[i, 1] = s1


@njit(parallel=True, fastmath=PAIR_MATH, cache=True)
def gathers_sqrt_div(x, vp, rho, pr, c, m, ns, nb, out):
    """gathers, with the distance's square root and two divisions per pair."""
    half = ns.shape[0] // 2
    dim = x.shape[1]
    for i in prange(x.shape[0]):
        s0 = 0.0
        s1 = 0.0
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2] if dim == 3 else 0.0
        rhoi = rho[i]
        for k in range(ns[i], ns[half + i]):
            j = np.uint32(nb[k])
            d0 = xi0 - x[j, 0]
            d1 = xi1 - x[j, 1]
            d2 = xi2 - x[j, 2] if dim == 3 else 0.0
            v = vp[j, 0] + vp[j, 1] + (vp[j, 2] if dim == 3 else 0.0)
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            s0 += (v + m[j]) / math.sqrt(r2)
            s1 += (pr[j] + c[j]) / ((r2 + 1e-6) * (rhoi + rho[j]))
        out[i, 0] = s0
        out[i, 1] = s1


def best(fs: dict, n: int, calls: int) -> dict:
    """The best time of each function, called in turn ``calls`` times (noise on a
    shared machine then falls on all of them alike), in ns per particle."""
    t = {k: math.inf for k in fs}
    for f in fs.values():
        f()
    for _ in range(calls):
        for k, f in fs.items():
            t0 = time.perf_counter()
            f()
            t[k] = min(t[k], time.perf_counter() - t0)
    return {k: v / n * 1e9 for k, v in t.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--calls", type=int, default=60)
    a = ap.parse_args()
    cfg = parse_config(B.block_scene(a.dim, 100_000))
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    sim.advance(1e18, 5)
    M, S, K, W, X, prm = sim.engine, sim.S, sim.K, sim.W, sim.X, sim.params
    n = sim.n
    half = sim.ns.shape[0] // 2
    entries = float((sim.ns[half:half + n] - sim.ns[:n]).mean())
    out = np.zeros((n, 2))
    args = (S.x, K.vp, K.rhop, K.pr, K.c, S.m, sim.ns, sim.nb, out)

    kernel = from_python(M._rates)   # a kernel only compiled code calls (sphrun.engine.jit)

    def rates():
        kernel(S.x, K.vp, K.rhop, K.Ep, S.T, S.m, S.ids, K.pr, K.ze, K.p, K.c, K.hk, sim.ns, sim.nb, S.a,
               S.drho, S.dE, K.nnb, K.ab, K.gr, K.ds, K.bn, S.al, S.dal, K.dc, X.lo, X.hi, X.t_start, X.t_end,
               X.acceleration, W.mirror_point, W.mirror_normal, W.image_map, W.image_shift, W.image_walls, prm,
               0.0, 1e-9)

    print(f"{a.dim}D, {n:,} particles, {entries:.1f} list entries a particle "
          f"(ns per particle, best of {a.calls} calls in turn)")
    for _ in range(a.rounds):
        t = best({"gathers": lambda: gathers(*args), "div": lambda: gathers_sqrt_div(*args), "rates": rates,
                  "step": lambda: sim.advance(1e18, 1)}, n, a.calls)
        print(f"gathers {t['gathers']:6.1f}   + sqrt + div {t['div']:6.1f}   rates {t['rates']:6.1f}   "
              f"step {t['step']:6.1f}   step - rates + gathers {t['step'] - t['rates'] + t['gathers']:6.1f}")

if __name__ == "__main__":
    main()
