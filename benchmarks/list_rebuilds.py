"""How often the neighbour list is rebuilt in real scenes, and the cost of a
step, for comparing two checkouts (or two settings) on the same work.

    python benchmarks/list_rebuilds.py [--steps N] CONFIG [CONFIG ...]
    PYTHONPATH=/tmp/old python benchmarks/list_rebuilds.py ...   # another checkout

Each config runs ``--steps`` steps after a warm-up of a tenth of them (the
compile is not timed) and prints its particle count, the share of the steps
that rebuilt the list, and microseconds per particle-step.  Paths are relative
to the shipped configs directory unless they exist as given.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from sphrun import layout as L
from sphrun.config import load_config
from sphrun.paper import configs_dir
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--steps", type=int, default=400)
    a = ap.parse_args()
    for name in a.configs:
        path = Path(name) if Path(name).exists() else configs_dir() / name
        cfg = load_config(path, {"time.end": 1e6})
        sim = Simulation(cfg, build_particles(cfg))
        sim.initialize()
        sim.advance(1e18, max(5, a.steps // 10))
        t0 = time.perf_counter()
        rep = sim.advance(1e18, a.steps)
        dt = time.perf_counter() - t0
        print(f"{path.stem:20s} {sim.n:8,d} particles  {rep.steps} steps  rebuilt at "
              f"{rep.obs[:, L.O_REBUILT].mean():5.1%} of the steps  "
              f"{dt / rep.steps / sim.n * 1e6:7.3f} us/particle-step", flush=True)


if __name__ == "__main__":
    main()
