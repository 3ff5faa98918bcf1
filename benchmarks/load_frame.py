"""Reading one frame of a large run back: the wall time and the memory of
``sphrun.load(run)`` followed by ``tr.position[-1]`` (fields read on demand), beside
reading every frame of every field (what ``np.asarray`` of each field does, and
what ``sphrun.load`` did before its fields were lazy).

A trajectory of N particles in 2D with F frames (position, velocity, density,
pressure) is written with sphrun's own writer (no simulation: random values),
then each reader runs in a fresh process, which reports its wall time and the
growth of its resident memory (psutil) while it holds what it read.

    python benchmarks/load_frame.py [--particles 10000000] [--frames 5] [--dir /tmp]

The file takes about N x F x 48 bytes (2.4 GB at the defaults).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

READERS = {
    "one frame (sphrun.load, tr.position[-1])":
        "tr = sphrun.load(RUN); x = tr.position[-1]; assert x.shape == (N, 2)",
    "every frame of every field (np.asarray of each)":
        "tr = sphrun.load(RUN); xs = [np.asarray(v) for v in tr.fields.values()]",
}

CHILD = """
import json, sys, time
import numpy as np, psutil
import sphrun, sphrun.io
RUN, N = sys.argv[1], int(sys.argv[2])
me = psutil.Process()
base = me.memory_info().rss
t0 = time.perf_counter()
{code}
wall = time.perf_counter() - t0
print(json.dumps({{"wall_s": wall, "rss_growth_mib": (me.memory_info().rss - base) / 2**20}}))
"""


def write_run(folder: Path, n: int, frames: int) -> Path:
    from sphrun.io import TrajectoryWriter

    folder.mkdir(parents=True, exist_ok=True)
    w = TrajectoryWriter(folder / "trajectory.h5", dim=2, mass=np.full(n, 1e-7), domain_lo=[0.0, 0.0],
                         domain_hi=[1.0, 1.0], fields=["position", "velocity", "density", "pressure"],
                         config_text="name: big\n", terms=[], provenance={"fluid_particles": n},
                         creator_version="benchmark")
    rng = np.random.default_rng(0)
    x = rng.random((n, 2))
    for k in range(frames):
        w.write_frame(k, 0.1 * k, {"position": x, "velocity": x - 0.5, "density": x[:, 0] + 1.0,
                                   "pressure": x[:, 1]})
    w.set_status("completed")
    w.close()
    return folder


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=10_000_000)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--dir", default=None, help="where to write the file (default: a temporary folder)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        run = write_run(Path(tmp) / "big", args.particles, args.frames)
        size = (run / "trajectory.h5").stat().st_size
        print(f"{args.particles:,} particles, {args.frames} frames, file {size / 2**30:.2f} GiB")
        for label, code in READERS.items():
            p = subprocess.run([sys.executable, "-c", CHILD.format(code=code), str(run), str(args.particles)],
                               capture_output=True, text=True, check=True)
            r = json.loads(p.stdout.splitlines()[-1])
            print(f"  {label:50s} {r['wall_s']:7.2f} s   resident memory +{r['rss_growth_mib']:8.0f} MiB")


if __name__ == "__main__":
    main()
