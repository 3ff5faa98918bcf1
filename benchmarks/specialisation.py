"""Specialised versus general engine: time per particle-step and bytes per particle.

    python benchmarks/specialisation.py [--steps 300]

For the paper's funnel drop test (configs/funnel.yaml, 3D) and a 2D dam-break
block, runs the scene with its minimal term set and again with every other
term switched on at a neutral value (energy equation, viscosity nu = 0,
buoyancy beta = 0, a zero push).  Both runs give the same trajectory (see
tests/test_specialisation.py); the ratio is what the unused terms would cost.
Minimal and general runs alternate, three times each, and the best is kept.
"""

from __future__ import annotations

import argparse
import copy
import time

import numba
import yaml

from sphrun.config import parse_config
from sphrun.engine import Simulation, bytes_per_particle
from sphrun.scenes import build_particles

from sphrun.bench import block_scene


def neutral(data: dict) -> dict:
    d = copy.deepcopy(data)
    dim = d["dimension"]
    ph = d.setdefault("physics", {})
    ph["energy_equation"] = True
    ph["viscosity"] = {"nu": 0.0}
    ph["buoyancy"] = {"beta": 0.0, "T0": 293.15}
    lo = d["domain"]["lo"]
    ph["external_forces"] = [{"lo": lo, "hi": [l + 1e-3 for l in lo], "t_end": 1.0, "acceleration": [0.0] * dim}]
    return d


def time_per_particle_step(data: dict, steps: int) -> tuple[float, int, Simulation]:
    cfg = parse_config(copy.deepcopy(data))
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    sim.advance(1e9, 10)
    t0 = time.perf_counter()
    done = 0
    while done < steps:
        done += sim.advance(1e9, steps - done).steps
    return (time.perf_counter() - t0) / (sim.n * done), bytes_per_particle(sim.spec), sim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=300)
    a = ap.parse_args()
    with open("configs/funnel.yaml") as f:
        funnel = yaml.safe_load(f)
    scenes = {"funnel drop test (3D, 3200 particles)": funnel,
              "dam-break block (2D, 10^4 particles)": block_scene(2, 10000)}
    print(f"numba threads {numba.get_num_threads()}")
    print(f"{'scene':40s} {'build':8s} {'us/particle-step':>17s} {'bytes/particle':>15s}")
    for name, data in scenes.items():
        best = {"minimal": float("inf"), "general": float("inf")}
        bpp = {}
        for _ in range(3):
            for build, d in (("minimal", data), ("general", neutral(data))):
                t, b, sim = time_per_particle_step(d, a.steps)
                best[build] = min(best[build], t)
                bpp[build] = b
        for build in ("minimal", "general"):
            print(f"{name:40s} {build:8s} {best[build] * 1e6:17.3f} {bpp[build]:15d}")
        print(f"{'':40s} {'ratio':8s} {best['general'] / best['minimal']:17.2f} "
              f"{bpp['general'] / bpp['minimal']:15.2f}   (general / minimal)")


if __name__ == "__main__":
    main()
