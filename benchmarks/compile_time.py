"""How long a new engine variant takes to be ready, for one or more checkouts,
in alternating fresh processes (these machines are shared: compare within one
run only).

    git worktree add /tmp/old <commit>
    python benchmarks/compile_time.py --rounds 2 /tmp/old .

Each round and checkout: a new process with that checkout first on the path
and an empty engine cache, which builds the scene (default the funnel) and
times ``Simulation.initialize()`` (the compile, in a child where the checkout
does that, the load from the cache and the first evaluation).  Prints one line
per process and the median per checkout.

``--set KEY=VALUE`` (YAML values, repeatable) changes the timed scene;
``--after`` first compiles the scene as it is into the same cache, untimed, so
the figure is a new variant's beside one the cache already holds (a sweep's
second combination of terms):

    python benchmarks/compile_time.py --after --set 'physics.density_diffusion={kind: molteni}' /tmp/old .

``--timeline`` also prints, for a checkout whose compile children log their
work (sphrun.precompile, ``SPHRUN_COMPILE_LOG``), each child's entries with
the seconds from the start of ``initialize()`` at which it started and
finished each.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
from sphrun.config import load_config
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation
import json
cfg = load_config(sys.argv[2], json.loads(sys.argv[3]))
sim = Simulation(cfg, build_particles(cfg))
t, start = time.perf_counter(), time.time()
sim.initialize()
print(start, time.perf_counter() - t)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkouts", nargs="+", type=Path)
    ap.add_argument("--scene", type=Path, default=Path(__file__).resolve().parent.parent / "configs" / "funnel.yaml")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override of the timed scene (the value is YAML)")
    ap.add_argument("--after", action="store_true",
                    help="compile the scene without the overrides into the same cache first, untimed")
    ap.add_argument("--timeline", action="store_true", help="print what each compile child did when")
    a = ap.parse_args()
    import json

    import yaml

    sets = dict((k, yaml.safe_load(v)) for k, v in (kv.split("=", 1) for kv in a.set))
    times: dict[Path, list[float]] = {c: [] for c in a.checkouts}
    for r in range(a.rounds):
        for c in a.checkouts:
            with tempfile.TemporaryDirectory(prefix="sphrun-compile-") as cache:
                env = dict(os.environ, SPHRUN_CACHE_DIR=cache)
                log = Path(cache) / "timeline.txt"
                if a.after:
                    subprocess.run([sys.executable, "-c", CHILD, str(c.resolve()), str(a.scene), "{}"], env=env,
                                   capture_output=True, text=True, check=True)
                if a.timeline:
                    env["SPHRUN_COMPILE_LOG"] = str(log)
                out = subprocess.run([sys.executable, "-c", CHILD, str(c.resolve()), str(a.scene), json.dumps(sets)],
                                     env=env, capture_output=True, text=True, check=True)
                start, t = (float(v) for v in out.stdout.split()[-2:])
                times[c].append(t)
                print(f"round {r + 1}  {c}  {t:.1f} s", flush=True)
                if a.timeline and log.exists():
                    for line in log.read_text().splitlines():
                        pid, entry, t0, t1 = line.split()
                        print(f"    child {pid}  {entry:14s} {float(t0) - start:6.2f} -> {float(t1) - start:6.2f} s")
    for c, ts in times.items():
        print(f"median  {c}  {statistics.median(ts):.1f} s  ({len(ts)} rounds)")


if __name__ == "__main__":
    main()
