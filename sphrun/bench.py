"""Engine benchmarks: cost per particle-step on standard scenes, and its scaling.

Scenes: a stiff-gas block on the floor of a closed box (the start of a dam
break), h = 1.3 dx, cubic spline, float64 (about 21 neighbours in 2D and 75 in
3D), at rest and sheared at up to c0/10 (so the neighbour list is rebuilt as
often as in a fast flow), and the paper's 1000-particle 3D stability run for
the small-scene step rate.  Timings exclude compilation (a warm-up chunk runs
first) and include everything a step does: kick, drift, walls, list checks and
rebuilds (with the sort), density, EOS, rates, kick, observables and checks.
Each figure is the best of ``repeats`` timed chunks, since shared machines are
noisy.
"""

from __future__ import annotations

import copy
import csv
import os
import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

import numba

from . import layout as L
from .config import load_config, parse_config
from .simulation import Simulation, StepReport
from .plotting import pyplot
from .scenes import build_particles


def block_scene(dim: int, n: int, hdx: float = 1.3, cell_size: str = "auto", precision: str = "float64",
                moving: bool = False) -> dict:
    """A block of ~n particles (side 1 m) at rest in a box, under gravity; or,
    ``moving``, sheared along x at up to c0/10 (4.5 m/s at the top, the design
    Mach number of a weakly compressible flow), so the neighbour list is rebuilt
    as often as in a fast flow."""
    side = max(1, round(n ** (1.0 / dim)))
    dx = 1.0 / side
    dom_hi = [2.0] * (dim - 1) + [1.5]
    g = [0.0] * dim
    g[-1] = -9.81
    scene = {
        "dimension": dim,
        "domain": {"lo": [0.0] * dim, "hi": dom_hi},
        "particles": {"spacing": dx, "blocks": [{"kind": "lattice", "lo": [0.0] * dim, "hi": [1.0] * dim}]},
        "name": f"block{dim}d" + ("_moving" if moving else ""),
        "kernel": {"hdx": hdx},
        "material": {"rho0": 1000.0, "eos": {"kind": "tait", "c0": 45.0, "gamma": 7.0}},
        "physics": {"gravity": g, "artificial_viscosity": {"alpha": 0.1, "beta": 0.0}},
        "boundaries": [{"kind": "box", "lo": [0.0] * dim, "hi": dom_hi}],
        "time": {"end": BENCH_END},
        "run": {"cell_size": cell_size, "precision": precision},
    }
    if moving:
        axis = "yz"[dim - 2]
        scene["particles"]["blocks"][0]["fields"] = {"velocity": [f"4.5 * {axis}"] + ["0"] * (dim - 1)}
    return scene


#: the scenes' end time: far beyond the steps measured, and near enough that their
#: dt stays above the engine's floor (1e-12 of the end time: a smaller dt stops a run)
BENCH_END = 1e3


@dataclass
class BenchResult:
    scene: str
    dim: int
    particles: int
    neighbours: float
    steps: int
    threads: int
    cell_size: str
    us_per_particle_step: float
    ns_per_pair: float
    steps_per_second: float
    bytes_per_particle: int
    list_rebuilds: float  # fraction of the steps that rebuilt the neighbour list


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores"


def _advance(sim: Simulation, steps: int, scene: str) -> StepReport:
    """``steps`` steps in one engine call (the obs buffer holds them); a step the
    engine refuses is an error, not a faster benchmark."""
    rep = sim.advance(1e18, steps)
    if rep.status != L.S_OK or rep.steps != steps:
        raise RuntimeError(f"benchmark {scene}: {rep.steps} of {steps} steps, then "
                           f"{L.STATUS_NAMES[rep.status]}")
    return rep


def measure(sim: Simulation, scene: str, steps: int, repeats: int = 3) -> BenchResult:
    sim.initialize()
    _advance(sim, max(5, steps // 10), scene)  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        rep = _advance(sim, steps, scene)
        best = min(best, (time.perf_counter() - t0) / steps)
        neigh = float(rep.obs[:, L.O_NEIGHBOURS].mean())
        rebuilt = float(rep.obs[:, L.O_REBUILT].mean())
    per = best / sim.n
    return BenchResult(
        scene=scene, dim=sim.dim, particles=sim.n, neighbours=neigh, steps=steps, threads=numba.get_num_threads(),
        cell_size=sim.cfg.run.cell_size, us_per_particle_step=per * 1e6,
        ns_per_pair=per * 1e9 / max(neigh, 1e-9), steps_per_second=1.0 / best,
        bytes_per_particle=round(sim.nbytes_per_particle()), list_rebuilds=rebuilt,
    )


def block(dim: int, n: int, steps: int, cell_size: str = "auto", repeats: int = 3,
          precision: str = "float64", moving: bool = False) -> BenchResult:
    cfg = parse_config(block_scene(dim, n, cell_size=cell_size, precision=precision, moving=moving))
    name = f"block {dim}D" + (" moving" if moving else "") + (" f32" if precision == "float32" else "")
    return measure(Simulation(cfg, build_particles(cfg)), name, steps, repeats)


def stability_1000(steps: int = 2000, cell_size: str = "auto", configs: Optional[Path] = None,
                   precision: str = "float64") -> BenchResult:
    from .paper import configs_dir

    path = (configs or configs_dir()) / "paper" / "stability_1000.yaml"
    cfg = load_config(path, {"run.cell_size": cell_size, "time.end": BENCH_END, "run.precision": precision})
    return measure(Simulation(cfg, build_particles(cfg)), "stability_1000 3D", steps)


def standard(quick: bool = False, cell_size: str = "auto", precision: str = "float64") -> list[BenchResult]:
    if quick:
        return [block(2, 2000, 20, cell_size, 1, precision), block(3, 2000, 10, cell_size, 1, precision)]
    return [block(2, 100_000, 100, cell_size, precision=precision),
            block(2, 100_000, 100, cell_size, precision=precision, moving=True),
            block(3, 100_000, 30, cell_size, precision=precision),
            block(3, 100_000, 30, cell_size, precision=precision, moving=True),
            stability_1000(2000, cell_size, precision=precision)]


def scaling(dim: int, sizes: list[int], cell_size: str = "auto", precision: str = "float64") -> list[BenchResult]:
    out = []
    for n in sizes:
        steps = int(min(400, max(10, 3e7 / n)))
        out.append(block(dim, n, steps, cell_size, repeats=2 if n >= 10**6 else 3, precision=precision))
    return out


def write_csv(results: list[BenchResult], path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(asdict(results[0]).keys()) + ["machine"])
        w.writeheader()
        for r in results:
            w.writerow({**asdict(r), "machine": machine()})


def plot_scaling(results: list[BenchResult], path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for dim in sorted({r.dim for r in results}):
        rs = [r for r in results if r.dim == dim]
        ax.semilogx([r.particles for r in rs], [r.us_per_particle_step for r in rs], "o-",
                    label=f"{dim}D, ~{rs[-1].neighbours:.0f} neighbours")
    ax.set_xlabel("particles")
    ax.set_ylabel("time per particle-step [us]")
    ax.set_ylim(bottom=0)
    ax.set_title(f"sphrun cost scaling ({results[0].threads} threads, {machine()})", fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


#: the longest a busy process of ``busy_comparison`` lives, whatever happens to sphrun [s]
BUSY_LIMIT = 900.0


def busy_comparison(n_busy: int, quick: bool = False, cell_size: str = "auto",
                    precision: str = "float64") -> list[BenchResult]:
    """The standard scenes with ``n_busy`` CPU-bound processes of this benchmark's
    own on the cores (each ends itself after BUSY_LIMIT seconds, and is killed
    when the benchmark ends), at three thread counts: all of numba's, one, and
    the count a run picks for the load (sphrun.threads.ThreadGovernor, after a
    one-second look).  The scene names carry the mode."""
    import subprocess
    import sys

    from .threads import ThreadGovernor

    cap = numba.get_num_threads()
    spin = f"import time\nt = time.time() + {BUSY_LIMIT}\nwhile time.time() < t:\n    pass\n"
    procs = [subprocess.Popen([sys.executable, "-c", spin]) for _ in range(n_busy)]
    out: list[BenchResult] = []
    try:
        time.sleep(0.5)
        gov = ThreadGovernor(interval=0.0)
        time.sleep(1.0)
        auto = gov.update(force=True)
        gov.restore()
        for label, n in ((f"{cap} threads", cap), ("1 thread", 1), (f"auto: {auto}", auto)):
            numba.set_num_threads(n)
            for r in standard(quick, cell_size, precision):
                r.scene = f"{r.scene} ({label})"
                out.append(r)
    finally:
        numba.set_num_threads(cap)
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()
    return out


# --------------------------------------------------------------- per-term cost
#: the optional terms a scene can switch off on its own: (term, config key, the value that switches it off)
OPTIONAL_TERMS = (
    ("artificial viscosity", "physics.artificial_viscosity", None),
    ("viscosity switch", "physics.artificial_viscosity.switch", None),
    ("artificial conductivity", "physics.artificial_conductivity", None),
    ("physical viscosity", "physics.viscosity", None),
    ("density diffusion", "physics.density_diffusion", None),
    ("particle shifting", "physics.shifting", None),
    ("transport velocity", "physics.transport_velocity", None),
    ("buoyancy", "physics.buoyancy", None),
    ("gravity", "physics.gravity", None),
    ("grad-h terms", "kernel.grad_h", False),
    ("pressure-energy formulation", "physics.formulation", "density_energy"),
    ("probes", "probes", []),
)


@dataclass
class TermCost:
    term: str
    key: str
    with_term: float       # us per particle-step, the scene as given
    without: Optional[float]  # the scene with the term off (None where it cannot be off alone)
    note: str = ""
    neighbours: float = 0.0   # mean neighbours of the run without the term (a term that changes the flow
    #                           changes them, and the cost per particle-step with them)

    @property
    def cost(self) -> Optional[float]:
        return None if self.without is None else self.with_term - self.without


def _get(d: dict, key: str):
    for part in key.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def term_costs(cfg, steps: Optional[int] = None, repeats: int = 5,
               on_line: Optional[callable] = None) -> tuple[BenchResult, list[TermCost]]:
    """What each optional term a scene switches on costs: the scene's time per
    particle-step (``measure``), and again with each term off alone (its own
    compiled engine), the difference being the term's cost.  A term whose
    removal the config's rules refuse, or whose scene does not run without it,
    is listed with the reason.  The scene as given is measured again after each
    variant, and each variant is compared with the mean of the scene's runs just
    before and after it (shared machines drift).  The scenes run
    from their start for ``steps`` steps (default: about 2 s of work each)."""
    from .errors import SphrunError
    from .loading import set_dotted

    base = cfg.model_dump(mode="json")
    base["time"]["end"] = BENCH_END
    base["time"]["max_steps"] = None

    def run(data: dict, name: str) -> BenchResult:
        c = parse_config(data)
        sim = Simulation(c, build_particles(c))
        return measure(sim, name, steps or int(min(400, max(10, 2e7 / max(sim.n, 1)))), repeats)

    name = cfg.name or "scene"
    refs = [run(base, name)]
    if on_line:
        on_line(f"{name}: {refs[0].us_per_particle_step:.4f} us per particle-step with every term it has")
    measured = []
    for term, key, off in OPTIONAL_TERMS:
        now = _get(base, key)
        if now is None or now is False or now == [] or now == off:
            continue
        data = copy.deepcopy(base)
        set_dotted(data, key, off)
        nn = 0.0
        try:
            res = run(data, f"{name} without {term}")
            r, note, nn = res.us_per_particle_step, "", res.neighbours
        except SphrunError as exc:  # the config's rules: this term cannot be off while the others are on
            r, note = None, str(exc).split(": ", 1)[-1]
        except RuntimeError as exc:  # the scene without it does not run (measure's refused step)
            r, note = None, str(exc).split(": ", 1)[-1]
        refs.append(run(base, name))  # the scene again, alternating with the variants (shared machines drift)
        measured.append((term, key, r, note, nn))
        if on_line:
            on_line(f"  without {term}: " + (f"{r:.4f} us" if r is not None else f"cannot be off alone ({note})"))
    ts = [b.us_per_particle_step for b in refs]
    ref = sorted(refs, key=lambda b: b.us_per_particle_step)[len(refs) // 2]  # the median run
    # each variant against the scene's runs just before and after it
    out = [TermCost(term, key, 0.5 * (ts[k] + ts[k + 1]), r, note, nn)
           for k, (term, key, r, note, nn) in enumerate(measured)]
    return ref, out


def write_term_csv(ref: BenchResult, costs: list[TermCost], path: Path) -> None:
    """The per-term table as CSV: term, config key, us per particle-step with it,
    without it, its cost and share (empty where it cannot be off alone), note."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scene", "term", "key", "us_with", "us_without", "us_cost", "share", "neighbours_with",
                    "neighbours_without", "note", "machine"])
        for c in costs:
            w.writerow([ref.scene, c.term, c.key, f"{c.with_term:.6g}",
                        "" if c.without is None else f"{c.without:.6g}",
                        "" if c.cost is None else f"{c.cost:.6g}",
                        "" if c.cost is None else f"{c.cost / c.with_term:.4f}", f"{ref.neighbours:.2f}",
                        f"{c.neighbours:.2f}" if c.without is not None else "", c.note, machine()])
