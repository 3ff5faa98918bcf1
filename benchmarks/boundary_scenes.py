"""Step cost of the validation scenes with boundary particles for the sphrun
checkout at PATH, one line, for comparing two checkouts in alternating
processes on a shared machine:

    git worktree add /tmp/old <commit>
    for k in 1 2; do
        SPHRUN_CACHE_DIR=/tmp/old-cache python benchmarks/boundary_scenes.py /tmp/old old
        python benchmarks/boundary_scenes.py . new
    done

Prints us per particle-step of the dam break (Koshizuka & Oka set-up), the
hydrostatic tank and, where the checkout has it, the dam break with wall
pressure (Marrone et al. set-up), each the best of 5 chunks of 200 steps after
200 steps of warm-up.
"""
import sys
import time

sys.path.insert(0, sys.argv[1])
from pathlib import Path  # noqa: E402

from sphrun.config import load_config  # noqa: E402
from sphrun.scenes import build_particles  # noqa: E402
from sphrun.simulation import Simulation  # noqa: E402

root = Path(sys.argv[1]) / "sphrun" / "configs" / "validation"
out = []
for name in ("dam_break", "hydrostatic_tank", "dam_break_pressure"):
    path = root / f"{name}.yaml"
    if not path.exists():
        continue
    cfg = load_config(path)
    sim = Simulation(cfg, build_particles(cfg))
    sim.initialize()
    sim.advance(1e18, 200)
    best = 1e9
    for _ in range(5):
        t = time.perf_counter()
        rep = sim.advance(1e18, 200)
        best = min(best, (time.perf_counter() - t) / rep.steps)
    out.append(f"{name} {best / sim.n * 1e6:.3f}")
print(sys.argv[2] if len(sys.argv) > 2 else "", "  ".join(out), flush=True)
