"""float32 against float64 on the same work: the bench's blocks (or any scene)
in both precisions in one process, timed chunks alternated, so a noisy machine
slows both alike.

    python benchmarks/precision.py [--dim 2 3] [--particles 100000] [--moving] [--rounds 5]
    python benchmarks/precision.py --config validation/dam_break.yaml --steps 200

Prints, per round, microseconds per particle-step of each precision and their
ratio (float32 over float64: below 1 is faster), then the medians.  The compile
is not timed (both variants run a warm-up first).  Config paths are relative
to the shipped configs directory unless they exist as given.
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from sphrun import bench as B
from sphrun import layout as L
from sphrun.config import load_config, parse_config
from sphrun.paper import configs_dir
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation


def _scene(a, dim: int, precision: str):
    if a.config:
        path = Path(a.config) if Path(a.config).exists() else configs_dir() / a.config
        return load_config(path, {"run.precision": precision, "time.end": 1e6})
    return parse_config(B.block_scene(dim, a.particles, precision=precision, moving=a.moving))


def _chunk(sim: Simulation, steps: int) -> float:
    t0 = time.perf_counter()
    rep = sim.advance(1e18, steps)
    if rep.status != L.S_OK or rep.steps != steps:
        raise SystemExit(f"{rep.steps} of {steps} steps, then {L.STATUS_NAMES[rep.status]}")
    return (time.perf_counter() - t0) / steps / sim.n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--particles", type=int, default=100_000)
    ap.add_argument("--moving", action="store_true", help="the sheared block")
    ap.add_argument("--config", help="a scene YAML instead of the bench's block")
    ap.add_argument("--steps", type=int, help="steps per chunk (default: 100 in 2D, 30 in 3D)")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    print(B.machine())
    for dim in ([0] if a.config else a.dim):
        sims = {}
        for precision in ("float64", "float32"):
            cfg = _scene(a, dim, precision)
            sim = sims[precision] = Simulation(cfg, build_particles(cfg))
            sim.initialize()
            _chunk(sim, 5)  # warm-up
        steps = a.steps or (100 if sims["float64"].dim == 2 else 30)
        label = a.config or f"block {dim}D" + (" moving" if a.moving else "")
        print(f"{label}: {sims['float64'].n} particles, {steps} steps a chunk")
        ratios = {"float64": [], "float32": []}
        for r in range(a.rounds):
            for precision in (("float64", "float32") if r % 2 == 0 else ("float32", "float64")):
                ratios[precision].append(_chunk(sims[precision], steps))
            f64, f32 = ratios["float64"][-1], ratios["float32"][-1]
            print(f"  round {r + 1}: float64 {f64:.4f}  float32 {f32:.4f} us/particle-step  ratio {f32 / f64:.3f}")
        m64, m32 = (statistics.median(ratios[p]) for p in ("float64", "float32"))
        print(f"  median: float64 {m64:.4f}  float32 {m32:.4f}  ratio {m32 / m64:.3f}")


if __name__ == "__main__":
    main()
