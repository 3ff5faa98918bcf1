"""One line of step costs for the sphrun checkout at PATH, for comparing two
checkouts in alternating processes on a shared machine.

    git worktree add /tmp/old <commit>
    for k in 1 2; do
        SPHRUN_CACHE_DIR=/tmp/old-cache python benchmarks/compare_checkouts.py /tmp/old old
        python benchmarks/compare_checkouts.py . new
    done

Prints us per particle-step for the 2D and 3D blocks of 10^5 particles at
rest and sheared ("m", as in ``sphrun bench``), and the 1000-particle 3D
stability run's steps per second; each the best of 6 chunks.  A checkout
older than the sheared bench scene gets the same shear added here.
"""
import sys, time
sys.path.insert(0, sys.argv[1])
import sphrun
from sphrun import bench as B
from sphrun.config import parse_config, load_config
from sphrun.engine import Simulation
from sphrun.scenes import build_particles
from pathlib import Path
def best(sim, steps, reps):
    sim.initialize(); sim.advance(1e18, max(3, steps // 5))
    b = 1e9
    for _ in range(reps):
        t = time.perf_counter(); r = sim.advance(1e18, steps); b = min(b, (time.perf_counter() - t) / r.steps)
    return b
out = []
for dim, n, st in [(2, 100000, 30), (3, 100000, 8)]:
    for mv in (False, True):
        try:
            sc = B.block_scene(dim, n, moving=mv)
        except TypeError:
            sc = B.block_scene(dim, n)
            if mv:
                sc["particles"]["blocks"][0]["fields"] = {"velocity": [f"4.5 * {'yz'[dim-2]}"] + ["0"] * (dim - 1)}
        sc["time"]["end"] = 1e3  # dt above the engine's floor (1e-12 of the end time), in any checkout
        cfg = parse_config(sc)
        sim = Simulation(cfg, build_particles(cfg))
        out.append(f"{dim}D{'m' if mv else ' '} {best(sim, st, 6) / sim.n * 1e6:.3f}")
cfg = load_config(Path(sys.argv[1]) / "configs/paper/stability_1000.yaml", {"time.end": 1e3})
sim = Simulation(cfg, build_particles(cfg))
out.append(f"st1000 {1 / best(sim, 300, 6):.0f}/s")
print(sys.argv[2], " | ".join(out), flush=True)
