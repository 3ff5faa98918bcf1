"""Time and memory of ``sphrun report`` on a large run: a 2D block of N
particles (default 10^6) falling in a box, 50 frames (the default frame count),
run once into a folder and then reported (metrics over every particle of every
frame, the snapshots and the player drawn from a subsample).

    python benchmarks/report_large.py [--particles N] [--frames F] [--steps S] [--folder DIR]

With ``--folder`` an earlier run there is reused (delete it to run again).
Prints the run's wall time and the part of it spent writing frames and
checkpoints, the report's wall time, and the resident memory (psutil; peak from
getrusage), with the frames' total size for scale.
"""

from __future__ import annotations

import argparse
import math
import resource
import tempfile
import time
from pathlib import Path

import psutil

import sphrun
from sphrun.config import parse_config
from sphrun.report import report_run


def scene(n: int, frames: int = 50, steps: int = 120) -> dict:
    side = int(round(math.sqrt(n)))
    dx = 1.0 / side
    return {
        "name": "report_large", "description": f"2D block of {side * side:,} particles falling in a box",
        "dimension": 2, "domain": {"lo": [0.0, 0.0], "hi": [2.0, 2.0]},
        "particles": {"spacing": dx, "blocks": [{"kind": "lattice", "lo": [0.5, 0.5], "hi": [1.5, 1.5]}]},
        "kernel": {"kind": "cubic_spline", "hdx": 1.3},
        "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 20.0, "gamma": 7.0}},
        "physics": {"artificial_viscosity": {"alpha": 0.1, "beta": 0.0}, "gravity": [0.0, -9.81]},
        "boundaries": [{"kind": "box", "lo": [0.0, 0.0], "hi": [2.0, 2.0]}],
        # about `steps` steps whatever N: dt ~ 0.25 h / c0 with h = 1.3 dx
        "time": {"end": steps * 0.25 * 1.3 * dx / 20.0},
        "output": {"frames": frames},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", type=int, default=1_000_000)
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--steps", type=int, default=120)
    ap.add_argument("--folder", type=Path, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run = (args.folder or Path(tmp)) / "run"
        if not (run / "summary.json").exists():
            t0 = time.perf_counter()
            res = sphrun.run(parse_config(scene(args.particles, args.frames, args.steps), "report_large"), run)
            wall = time.perf_counter() - t0
            print(f"run: {wall:.1f} s ({res.status}, {res.steps} steps, {res.particle_steps_per_second:,.0f} "
                  f"particle-steps/s), frames and checkpoints written in {res.output_time:.1f} s "
                  f"({res.output_time / args.frames:.2f} s a frame, {100 * res.output_time / wall:.1f} % of the run), "
                  f"peak resident memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10:,.0f} MiB")
        size = (run / "trajectory.h5").stat().st_size
        proc = psutil.Process()
        rss0 = proc.memory_info().rss
        t0 = time.perf_counter()
        rep = report_run(run)
        dt = time.perf_counter() - t0
        rss1 = proc.memory_info().rss
        print(f"report of {rep.metrics.particles:,} particles, {rep.metrics.steps} steps, trajectory "
              f"{size / 2**20:,.0f} MiB: {dt:.1f} s, resident memory +{(rss1 - rss0) / 2**20:,.0f} MiB after it, "
              f"peak of the process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10:,.0f} MiB")


if __name__ == "__main__":
    main()
