"""sphrun's dam break against PySPH's stock example on the same work: wall time
per particle-step, neighbour search included, compilation excluded.

PySPH is a measurement here, not a dependency: ``pip install pysph`` in a
separate environment and pass its interpreter:

    python benchmarks/pysph_dam_break.py --pysph-python /path/to/venv/bin/python \\
        [--dx 0.03] [--tf 0.05] [--rounds 2]

Both are the same scene: a 1 x 2 m water column in a 4 m tank, Tait gas with
c0 = 10 sqrt(2 g H), gamma 7, Monaghan viscosity alpha 0.1, h = 1.3 dx.
PySPH runs ``pysph.examples.dam_break_2d`` (WCSPH scheme, Wendland quintic,
PEC integrator, adaptive dt, two boundary layers) serial and with
``--openmp`` on two threads; sphrun runs ``configs/validation/dam_break.yaml``
(cubic spline, leap-frog, three boundary layers) at the same spacing with one
and two threads.  The two alternate, ``--rounds`` times.  Particle-steps per
second: PySPH's "Run took" (after its set-up and compilation) and its step
count (the final output's solver data); sphrun's ``particle_steps_per_second``
of the run summary (the stepping loop, output included).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

COUNT = """
import glob, sys
from pysph.solver.utils import load
files = sorted(glob.glob(sys.argv[1] + '/dam_break_2d_*.*'), key=lambda f: int(f.rsplit('_', 1)[1].split('.')[0]))
print(load(files[-1])['solver_data']['count'])
"""


def pysph(python: str, dx: float, tf: float, threads: int, folder: Path) -> dict:
    args = [python, "-m", "pysph.examples.dam_break_2d", "--dx", str(dx), "--tf", str(tf), "--pfreq", "100000000",
            "-d", str(folder)]
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    if threads > 1:
        args.append("--openmp")
    # not check=True: the example's post-processing (after the run) needs matplotlib
    p = subprocess.run(args, capture_output=True, text=True, env=env)
    found = re.search(r"Run took: ([0-9.]+) secs", p.stdout)
    if found is None:
        sys.exit(f"PySPH did not run: {p.stderr.strip().splitlines()[-1:]}")
    took = float(found.group(1))
    total = int(re.search(r"Total: (\d+)", p.stdout).group(1))
    steps = int(subprocess.run([python, "-c", COUNT, str(folder)], capture_output=True, text=True,
                               check=True).stdout.split()[-1])
    return {"code": f"PySPH WCSPH, {threads} thread{'s' if threads > 1 else ''}", "particles": total,
            "steps": steps, "seconds": took, "per_second": total * steps / took}


def sphrun_run(dx: float, tf: float, threads: int, folder: Path) -> dict:
    code = (f"import sphrun; cfg = sphrun.load_config({str(ROOT / 'configs/validation/dam_break.yaml')!r}, "
            f"{{'particles.spacing': {dx}, 'time.end': {tf}, 'output.frames': 1, 'run.threads': {threads}}}); "
            f"sphrun.run(cfg, {str(folder)!r})")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    s = json.loads((folder / "summary.json").read_text())
    return {"code": f"sphrun, {threads} thread{'s' if threads > 1 else ''}", "particles": s["particles"],
            "steps": s["steps"], "seconds": s["particles"] * s["steps"] / s["particle_steps_per_second"],
            "per_second": s["particle_steps_per_second"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pysph-python", required=True)
    ap.add_argument("--dx", type=float, default=0.03)
    ap.add_argument("--tf", type=float, default=0.05)
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(a.rounds):
            for name, f, th in (("p1", pysph, 1), ("s1", sphrun_run, 1), ("p2", pysph, 2), ("s2", sphrun_run, 2)):
                d = Path(tmp) / f"{name}_{k}"
                r = f(a.pysph_python, a.dx, a.tf, th, d) if f is pysph else f(a.dx, a.tf, th, d)
                print(f"round {k}  {r['code']:24s} {r['particles']:7,d} particles {r['steps']:6,d} steps "
                      f"{r['seconds']:8.2f} s  {1e6 / r['per_second']:7.3f} us per particle-step", flush=True)


if __name__ == "__main__":
    main()
