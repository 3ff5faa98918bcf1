"""Whether two checkouts compute the same trajectories, to the bit: a check for
changes that should only make the engine faster or its compile shorter.

    git worktree add /tmp/old <commit>
    python benchmarks/same_results.py /tmp/old .

Each checkout runs in a fresh process with an empty engine cache of its own
(so each compiles its engine as a first run does) five scenes for 200 steps:
the funnel (3D, finite walls), paper/stability_100, validation/dam_break
(boundary particles), validation/sedov_2d (an ideal gas, adaptive h) and the
dam break in float32.  Positions, velocities, densities, the counters and
every observable of each step are then compared with ``array_equal`` (NaN
equal to NaN).  Prints one line per scene; exit code 1 where any differ.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

#: (config under configs/, overrides)
SCENES = [("funnel.yaml", {}), ("paper/stability_100.yaml", {}), ("validation/dam_break.yaml", {}),
          ("validation/sedov_2d.yaml", {}), ("validation/dam_break.yaml", {"run.precision": "float32"})]
FIELDS = ("x", "v", "rho")

CHILD = r"""
import json, sys
import numpy as np
root, out, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
sys.path.insert(0, root)
from sphrun.config import load_config
from sphrun.scenes import build_particles
from sphrun.simulation import Simulation
res = {}
for k, (name, over) in enumerate(json.loads(sys.argv[4])):
    cfg = load_config(f"{root}/configs/{name}", over)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    rep = sim.advance(1e18, steps)
    for f in ("x", "v", "rho"):
        res[f"{k}_{f}"] = getattr(sim.S, f)
    res[f"{k}_counters"] = sim.counters
    res[f"{k}_obs"] = rep.obs
np.savez(out, **res)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args()
    import json
    import os

    with tempfile.TemporaryDirectory(prefix="sphrun-same-") as tmp:
        outs = []
        for k, root in enumerate((args.a, args.b)):
            out = Path(tmp) / f"{k}.npz"
            env = dict(os.environ, SPHRUN_CACHE_DIR=str(Path(tmp) / f"cache{k}"))
            subprocess.run([sys.executable, "-c", CHILD, str(root.resolve()), str(out), str(args.steps),
                            json.dumps(SCENES)], env=env, check=True, cwd=tmp)
            outs.append(np.load(out))
        a, b = outs
        differ = 0
        for k, (name, over) in enumerate(SCENES):
            keys = [f"{k}_{f}" for f in (*FIELDS, "counters", "obs")]
            bad = [key.split("_", 1)[1] for key in keys if not np.array_equal(a[key], b[key], equal_nan=True)]
            differ += bool(bad)
            label = name + (f" {over}" if over else "")
            print(f"{label:50s} {'identical' if not bad else 'differ: ' + ', '.join(bad)}")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
