"""Cost of writing frames: wall time per frame for 200 and 2,000 frames of 1,000
2D particles (position, velocity, density, pressure), through the run's own
writer (H5MD datasets, the per-frame virtual datasets of the XDMF sidecar, the
flush, the sidecar).  A cost per frame that stays flat as the frame count grows
means output is linear in the number of frames.

    python benchmarks/output_frames.py [--particles N]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from sphrun.io import TrajectoryWriter


def seconds(nframes: int, n: int, folder: Path) -> float:
    w = TrajectoryWriter(folder / f"t{nframes}.h5", dim=2, mass=np.ones(n), domain_lo=[0, 0], domain_hi=[1, 1],
                         fields=["position", "velocity", "density", "pressure"], config_text="{}\n", terms=[],
                         provenance={}, creator_version="bench")
    data = {"position": np.random.default_rng(0).random((n, 2)), "velocity": np.zeros((n, 2)),
            "density": np.ones(n), "pressure": np.ones(n)}
    t0 = time.perf_counter()
    for k in range(nframes):
        w.write_frame(k, 1e-3 * k, data)
    w.close()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", type=int, default=1000)
    n = ap.parse_args().particles
    with tempfile.TemporaryDirectory() as d:
        for nf in (200, 2000):
            t = seconds(nf, n, Path(d))
            print(f"{nf:5d} frames of {n} particles: {t:6.2f} s, {1e3 * t / nf:6.2f} ms per frame")


if __name__ == "__main__":
    main()
