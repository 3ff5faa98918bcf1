"""Cost of the rebuild a resume makes of a trajectory whose XDMF links a kill
cut (sphrun.repair.rebuild): every object but the links copied into a new
file, the links made again.  Timed on files written by the run's own writer,
against copying the same file with shutil.copyfile, for a large frame
(10^6 2D particles, 20 frames) and many frames (1,000 particles, 2,000 frames).

    python benchmarks/rebuild.py [--folder DIR]

The folder must have room for each file twice (about 1 GiB for the first).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from sphrun.io import TrajectoryWriter
from sphrun.repair import rebuild


def written(path: Path, n: int, frames: int) -> Path:
    w = TrajectoryWriter(path, dim=2, mass=np.ones(n), domain_lo=[0, 0], domain_hi=[1, 1],
                         fields=["position", "velocity", "density", "pressure"], config_text="{}\n", terms=[],
                         provenance={}, creator_version="bench")
    rng = np.random.default_rng(0)
    data = {"position": rng.random((n, 2)), "velocity": rng.random((n, 2)), "density": rng.random(n),
            "pressure": rng.random(n)}
    for k in range(frames):
        w.write_frame(k, 1e-3 * k, data)
    w.close()
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--folder", default=None, help="where the files go (default: a temporary folder)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=a.folder) as d:
        for n, frames in ((1_000_000, 20), (1000, 2000)):
            path = written(Path(d) / f"t{n}_{frames}.h5", n, frames)
            t0 = time.perf_counter()
            shutil.copyfile(path, Path(d) / "copy.h5")
            t_copy = time.perf_counter() - t0
            t0 = time.perf_counter()
            out = rebuild(path)
            t_rebuild = time.perf_counter() - t0
            size = path.stat().st_size / 2**20
            print(f"{n:>9,} particles, {frames:5d} frames, {size:7.1f} MiB: rebuilt in {t_rebuild:6.2f} s, "
                  f"copied in {t_copy:5.2f} s")
            out.unlink()
            (Path(d) / "copy.h5").unlink()
            path.unlink()


if __name__ == "__main__":
    main()
