"""Where a new engine variant's compile time goes, function by function.

    python benchmarks/compile_profile.py
    python benchmarks/compile_profile.py --after --set physics.density=summation

Compiles the scene (default the funnel) in this one process, from an empty
engine cache of its own (not in the two compile children a run uses, so the
figures add up to the CPU time of a compile, not to its wall time).  Prints:

- for each compiled function, the seconds of its compile less those of the
  functions it compiled on the way (numba's ``numba:compile`` events), and the
  parallel loops (``prange``) numba made a kernel of in it;
- LLVM's share: the optimisation passes and the machine-code emission, summed
  over every library.

``--set KEY=VALUE`` (YAML values, repeatable) changes the scene; ``--after``
first compiles the scene as it is, untimed, so the profile is a second
variant's beside one the cache holds.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", type=Path, default=ROOT / "configs" / "funnel.yaml")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override of the profiled scene (the value is YAML)")
    ap.add_argument("--after", action="store_true", help="compile the scene without the overrides first, untimed")
    ap.add_argument("--top", type=int, default=25, help="functions listed")
    a = ap.parse_args()
    os.environ["SPHRUN_CACHE_DIR"] = tempfile.mkdtemp(prefix="sphrun-profile-")
    sys.path.insert(0, str(ROOT))
    import yaml
    from llvmlite.binding import newpassmanagers
    from numba.core import codegen, event
    from numba.parfors import parfor_lowering

    import sphrun.simulation as simulation
    from sphrun.config import load_config
    from sphrun.scenes import build_particles

    simulation.compile_in_child = lambda *args, **kwargs: False   # compile here, where the events are seen

    own = collections.Counter()     # function -> seconds of its compile less its callees'
    loops = collections.Counter()   # function -> parallel loops made kernels
    llvm = collections.Counter()    # "passes" / "emission" -> seconds
    stack = []

    class Compiles(event.Listener):
        def on_start(self, ev):
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, ev):
            t0, inner = stack.pop()
            dt = time.perf_counter() - t0
            if stack:
                stack[-1][1] += dt
            fn = getattr(ev.data.get("dispatcher"), "py_func", None)
            module = (getattr(fn, "__module__", None) or "?").split(".")[-1]
            own[f"{module[:22]}:{getattr(fn, '__qualname__', '?')}"] += dt - inner

    def timed(owner, name, key):
        orig = getattr(owner, name)

        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return orig(*args, **kwargs)
            finally:
                llvm[key] += time.perf_counter() - t0
        setattr(owner, name, wrapper)

    timed(newpassmanagers.ModulePassManager, "run", "optimisation passes")
    timed(newpassmanagers.FunctionPassManager, "run", "optimisation passes")
    timed(codegen.JitEngine, "finalize_object", "machine-code emission")
    make_kernel = parfor_lowering._create_gufunc_for_parfor_body

    def counted(lowerer, *args, **kwargs):
        loops[lowerer.fndesc.qualname] += 1
        return make_kernel(lowerer, *args, **kwargs)
    parfor_lowering._create_gufunc_for_parfor_body = counted

    sets = dict((k, yaml.safe_load(v)) for k, v in (kv.split("=", 1) for kv in a.set))
    if a.after:
        cfg = load_config(a.scene, {})
        simulation.Simulation(cfg, build_particles(cfg)).initialize()
        own.clear(), loops.clear(), llvm.clear()
    cfg = load_config(a.scene, sets)
    sim = simulation.Simulation(cfg, build_particles(cfg))
    event.register("numba:compile", Compiles())
    t0, c0 = time.perf_counter(), time.process_time()
    sim.initialize()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    label = f"{a.scene.name} {sets}" if sets else a.scene.name
    print(f"{label}: compiled in one process in {wall:.1f} s ({cpu:.1f} s CPU)")
    print(f"{'s':>6}  {'loops':>5}  function (its own compile, less the functions it compiled)")
    for name, s in own.most_common(a.top):
        print(f"{s:6.2f}  {loops.get(name.split(':', 1)[1], 0) or '':>5}  {name}")
    print(f"{sum(own.values()):6.2f}  {sum(loops.values()):>5}  in all")
    for key, s in llvm.items():
        print(f"{s:6.2f}         LLVM {key}")


if __name__ == "__main__":
    main()
