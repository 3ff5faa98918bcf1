"""Where a step's time goes: each compiled kernel of the engine timed on its own.

    python benchmarks/profile_step.py --dim 2 --particles 100000
    python benchmarks/profile_step.py --stability-1000
    python benchmarks/profile_step.py --precision float32
    python benchmarks/profile_step.py --config configs/funnel.yaml --steps 3000

Each kernel is called ``--repeats`` times on the state of a scene that has
already taken ``--steps`` steps (20); the total is compared with a full step.  The list
build runs at most every few steps (the full step's line says how often).  Times are
per call and per particle (all threads together).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sphrun import bench as B
from sphrun import layout as L
from sphrun.config import load_config, parse_config
from sphrun.engine.grid import bin_particles
from sphrun.engine.jit import from_python
from sphrun.simulation import Simulation
from sphrun.paper import configs_dir
from sphrun.scenes import build_particles


#: the parts a list rebuild adds to a step (bin is part of sort)
REBUILD = ("bin (serial)", "sort", "list build", "list rebuild")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--particles", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--cell-size", default="auto")
    ap.add_argument("--moving", action="store_true", help="the sheared block (the list is rebuilt)")
    ap.add_argument("--precision", default="float64", help="float64 or float32")
    ap.add_argument("--stability-1000", action="store_true", help="the paper's 1000-particle 3D stability run")
    ap.add_argument("--config", help="a scene's YAML config instead of the block")
    ap.add_argument("--steps", type=int, default=20, help="steps taken before the kernels are timed")
    a = ap.parse_args()
    if a.config:
        cfg = load_config(a.config, {"run.precision": a.precision})
    elif a.stability_1000:
        cfg = load_config(configs_dir() / "paper" / "stability_1000.yaml",
                          {"time.end": 1e3, "run.cell_size": a.cell_size, "run.precision": a.precision})
    else:
        cfg = parse_config(B.block_scene(a.dim, a.particles, cell_size=a.cell_size, moving=a.moving,
                                         precision=a.precision))
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    sim.advance(1e18, a.steps)
    M = sim.engine
    S, K, G, prm = sim.S, sim.K, sim.G, sim.params
    W, X = sim.W, sim.X
    cnt = sim.counters.copy()
    obs = np.zeros((4, L.N_OBS))
    ident = np.arange(sim.n)
    moved_apart, rates = from_python(M._moved_apart), from_python(M._rates)   # kernels (sphrun.engine.jit)
    kernels = {
        "bin (serial)": lambda: bin_particles(S.x, G.lo, G.inv_cell, G.ncell, S.cell.copy(), G.cell_start,
                                                G.fill, G.order),
        "sort": lambda: M._sort(S, sim.B, G),  # bin + gather into the second buffer
        # from nothing (count, then fill), as at the start and after a resume
        "list build": lambda: M.build_list(S.x, S.cell, G, sim.ns, sim.nb, sim.xref, prm, False),
        # a rebuild in a run: one pass into room sized from the previous counts (the order is
        # the identity here, so the cost of copying it in is part of the figure)
        "list rebuild": lambda: (G.order.__setitem__(slice(None), ident),
                                 M.build_list(S.x, S.cell, G, sim.ns, sim.nb, sim.xref, prm, True)),
        "list check": lambda: moved_apart(S.x, sim.xref, prm),
        "evaluate": lambda: M._evaluate(S, K, G, sim.W, sim.X, sim.ns, sim.nb, prm, cnt, 0.0, 1e-9),
        # its pair loop alone (momentum, continuity, energy and the optional terms)
        "  rates": lambda: rates(S.x, K.vp, K.rhop, K.Ep, S.T, S.m, S.ids, K.pr, K.ze, K.p, K.c, K.hk, sim.ns,
                                    sim.nb, S.a, S.drho, S.dE, K.nnb, K.ab, K.gr, K.ds, K.bn, S.al, S.dal, K.dc,
                                    X.lo, X.hi, X.t_start, X.t_end, X.acceleration, W.mirror_point,
                                    W.mirror_normal, W.image_map, W.image_shift, W.image_walls, prm, 0.0, 1e-9),
        "observe": lambda: M.observe(S, K, G, prm, obs, 0),
        "kick": lambda: M._kick_only(S, prm, 0.0),
        "kick + drift": lambda: M._step(S, K, G, sim.W, prm, 0.0, 1e-9),
    }
    ncell = G.ncell
    print(f"{sim.dim}D, {sim.n:,} particles, cells reach {int(ncell[3])}")
    total = 0.0
    for name, f in kernels.items():
        f()
        t0 = time.perf_counter()
        for _ in range(a.repeats):
            f()
        dt = (time.perf_counter() - t0) / a.repeats
        total += dt if name not in REBUILD and not name.startswith(" ") else 0.0
        print(f"{name:13s} {dt * 1e6:10.1f} us {dt / sim.n * 1e9:8.2f} ns/particle")
    steps = max(10, a.repeats * 5)
    t0 = time.perf_counter()
    rep = sim.advance(1e18, steps)
    dt = (time.perf_counter() - t0) / rep.steps
    print(f"{'every step':13s} {total * 1e6:10.1f} us (the parts but bin, sort and list build, which a "
          "rebuild adds)")
    print(f"{'full step':13s} {dt * 1e6:10.1f} us {dt / sim.n * 1e6:8.3f} us/particle, {1 / dt:.0f} steps/s, "
          f"{rep.obs[:, L.O_NEIGHBOURS].mean():.1f} neighbours, list rebuilt at "
          f"{rep.obs[:, L.O_REBUILT].mean():.0%} of the steps")


if __name__ == "__main__":
    main()
