"""Resident memory of a long run: ``sphrun run`` on a 16-particle 2D block with a
fixed dt and an end time it never reaches (tens of thousands of steps a second,
every step's observables written), sampled every few seconds, then stopped with
SIGINT.  Flat memory means nothing per step is kept in memory (the observables
go to the file; the summary keeps running totals; HDF5's chunk cache is bounded).

    python benchmarks/output_memory.py [--seconds 36] [--every 6]
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil
import yaml

SCENE = {
    "name": "long", "dimension": 2, "seed": 3, "domain": {"lo": [-1, -1], "hi": [2, 2]},
    "particles": {"spacing": 0.25, "blocks": [{"kind": "lattice", "lo": [0, 0], "hi": [1, 1]}]},
    "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 10.0, "gamma": 7.0}},
    "time": {"end": 1.0e6, "dt": 0.001}, "output": {"frames": 1},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=36.0)
    ap.add_argument("--every", type=float, default=6.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "long.yaml"
        cfg.write_text(yaml.safe_dump(SCENE))
        proc = subprocess.Popen([sys.executable, "-m", "sphrun.cli", "run", str(cfg), "-o", f"{tmp}/run", "-q"],
                                stdout=subprocess.DEVNULL)
        me, t0, samples = psutil.Process(proc.pid), time.time(), []
        try:
            while time.time() - t0 < args.seconds:
                time.sleep(args.every)
                samples.append((time.time() - t0, me.memory_info().rss / 2**20))
                print(f"t = {samples[-1][0]:5.1f} s   RSS {samples[-1][1]:7.1f} MiB", flush=True)
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(60)
        (t1, r1), (t2, r2) = samples[0], samples[-1]
        print(f"growth {(r2 - r1) / (t2 - t1):.3f} MiB/s between t = {t1:.0f} and {t2:.0f} s")


if __name__ == "__main__":
    main()
