"""Engine throughput on a 2D or 3D stiff-gas block (dam-break start) in a closed box.

    python benchmarks/throughput.py --dim 2 --n 10000 --steps 400

Prints particles, mean neighbours, particle-steps per second and microseconds
per particle-step, measured after a warm-up chunk (compilation excluded).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numba

from sphrun.config import parse_config
from sphrun.engine import Simulation
from sphrun.scenes import build_particles


def block_scene(dim: int, n: int, hdx: float = 1.3) -> dict:
    side = round(n ** (1.0 / dim))
    dx = 1.0 / side
    lo, hi = [0.0] * dim, [1.0] * dim
    dom_hi = [2.0] * (dim - 1) + [1.5]
    g = [0.0] * dim
    g[-1] = -9.81
    return {
        "name": f"bench{dim}d", "dimension": dim,
        "domain": {"lo": [0.0] * dim, "hi": dom_hi},
        "particles": {"spacing": dx, "blocks": [{"kind": "lattice", "lo": lo, "hi": hi}]},
        "kernel": {"hdx": hdx},
        "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 45.0, "gamma": 7.0}},
        "physics": {"gravity": g, "artificial_viscosity": {"alpha": 0.1, "beta": 0.0}},
        "boundaries": [{"kind": "box", "lo": [0.0] * dim, "hi": dom_hi}],
        "time": {"end": 10.0},
    }


def measure(dim: int, n: int, steps: int, hdx: float = 1.3) -> dict:
    cfg = parse_config(block_scene(dim, n, hdx))
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    sim.advance(1e9, 20)  # warm-up
    t0 = time.perf_counter()
    done = 0
    while done < steps:
        rep = sim.advance(1e9, steps - done)
        done += rep.steps
    wall = time.perf_counter() - t0
    nb = float(rep.obs[:, 14].mean())
    return {"dim": dim, "particles": sim.n, "neighbours": nb, "steps": done, "wall_s": wall,
            "particle_steps_per_s": sim.n * done / wall, "us_per_particle_step": wall / (sim.n * done) * 1e6,
            "threads": numba.get_num_threads()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--hdx", type=float, default=1.3)
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    if a.threads:
        numba.set_num_threads(a.threads)
    r = measure(a.dim, a.n, a.steps, a.hdx)
    cpu = platform.processor() or platform.machine()
    print(f"machine: {cpu}, {os.cpu_count()} cores, numba threads {r['threads']}")
    print(f"{r['dim']}D  particles {r['particles']:,}  mean neighbours {r['neighbours']:.1f}  steps {r['steps']}")
    print(f"{r['particle_steps_per_s']:,.0f} particle-steps/s  = {r['us_per_particle_step']:.3f} us per particle-step")


if __name__ == "__main__":
    main()
