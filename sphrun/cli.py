"""Command-line interface: a thin layer over :mod:`sphrun.runner` and friends.

Exit codes: 0 completed, 1 internal failure, 2 bad input, 3 unstable,
130/143 interrupted by SIGINT/SIGTERM.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import List, Optional

try:  # Ctrl-C while the CLI starts (these imports take about a second): a clean exit, no traceback
    import typer
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from . import __version__
    from .config import SceneConfig
    from .errors import SphrunError
    from .loading import load_config
    from .safe_yaml import YamlRefused, parse as parse_yaml
    from .shipped import shipped_configs
except KeyboardInterrupt:
    sys.exit(130)

# rich_markup_mode=None: click's plain help, which shows a flag without a value placeholder
# (typer's rich panels print "<bool>" beside every flag, as if it took a value)
app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
                  help="sphrun: batch SPH experiments (gas / stiff gas) with H5MD output.")
err = Console(stderr=True, highlight=False)
out = Console(highlight=False, soft_wrap=True)


def _fail(exc: SphrunError) -> "typer.Exit":
    err.print(f"[bold red]error:[/] {exc}", markup=True, soft_wrap=True)
    return typer.Exit(exc.exit_code)


def _overrides(items: List[str]) -> dict:
    """``--set KEY=VALUE`` items as {key: value}, each value read as YAML by the
    strict parser (:mod:`sphrun.safe_yaml`)."""
    result = {}
    for item in items:
        if "=" not in item:
            raise SphrunError(f"--set {_cut(item)}: expected KEY=VALUE, e.g. time.end=0.5")
        k, v = item.split("=", 1)
        try:
            result[k.strip()] = parse_yaml(v)
        except YamlRefused as exc:
            inner = f"{exc.path}: " if exc.path else ""
            raise SphrunError(f"--set {_cut(k.strip())}: value refused: {inner}{exc.message}") from None
    return result


def _cut(text: str, width: int = 80) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."


def _load(path: Path, sets: List[str]) -> SceneConfig:
    return load_config(path, _overrides(sets))


@app.command()
def run(
    configs: List[Path] = typer.Argument(..., help="scene YAML file(s)"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="output folder (one config only)"),
    results: Path = typer.Option(Path("results"), "--results", help="root of per-config output folders"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace an earlier run in the folder"),
    max_steps: Optional[int] = typer.Option(None, "--max-steps", min=1, help="stop after this many steps"),
    threads: Optional[int] = typer.Option(None, "--threads", min=1, help="numba threads"),
    sets: List[str] = typer.Option([], "--set", help="override a config key: KEY=VALUE (dotted path)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar"),
    resume_run: bool = typer.Option(False, "--resume", help="continue the run in the output folder from its "
                                                            "last checkpoint"),
    ignore_config: bool = typer.Option(False, "--ignore-config", help="with --resume: continue even where the "
                                                                      "config differs from the run's"),
):
    """Run scene(s); each writes trajectory.h5 (+ .xdmf), config.yaml and summary.json."""
    from .runner import default_outdir, resume as resume_scene, run as run_scene

    if output is not None and len(configs) > 1:
        raise _fail(SphrunError("-o/--output takes one config; use --results for several"))
    worst = 0
    for path in configs:
        try:
            cfg = _load(path, sets + ([f"run.threads={threads}"] if threads else []))
            outdir = output if output is not None else default_outdir(cfg, results)
            with _progress(quiet) as prog:
                task = prog.add_task(cfg.name or path.stem, total=cfg.time.end, info="setting up")

                def on_progress(p, task=task, prog=prog):
                    prog.update(task, completed=p.time,
                                info=f"t={p.time:.4g}s step {p.step} dt={p.dt:.3g} CFL={p.cfl:.3g}")

                if resume_run and (outdir / "trajectory.h5").exists():
                    from .loading import dump_config

                    res = resume_scene(outdir, max_steps=max_steps, on_progress=on_progress,
                                       expect_config=dump_config(cfg), ignore_config=ignore_config)
                else:
                    res = run_scene(cfg, outdir, overwrite=overwrite, max_steps=max_steps, source=str(path),
                                    config_path=path, on_progress=on_progress,
                                    on_start=lambda sim, task=task, prog=prog: prog.update(task, info=_stage(sim),
                                                                                  refresh=True),
                                    on_warning=lambda w: err.print(f"[yellow]warning:[/] {w}", markup=True))
                prog.update(task, completed=res.time)
        except SphrunError as exc:
            raise _fail(exc)
        _summary(res)
        worst = max(worst, res.exit_code)
    raise typer.Exit(worst)


def _progress(quiet: bool):
    """A progress bar on a terminal; where stderr is not one (a batch job, nohup,
    CI) a plain line every :data:`LINE_SECONDS` instead, so a log shows the run
    moving rather than nothing until the end."""
    if not quiet and not err.is_terminal:
        return _ProgressLines(err)
    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
        TextColumn("{task.fields[info]}"), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
        console=err, disable=quiet, transient=False,
    )


#: seconds between progress lines when stderr is not a terminal (SPHRUN_PROGRESS_SECONDS sets it)
LINE_SECONDS = float(os.environ.get("SPHRUN_PROGRESS_SECONDS", "30"))


class _ProgressLines:
    """The progress bar's interface (add_task, update, advance) printing one line
    per task at most every LINE_SECONDS, plus its first and its last state."""

    def __init__(self, console: Console):
        self.console = console
        self.tasks: dict[int, dict] = {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for t in self.tasks.values():
            if t["printed"] != (t["completed"], t["info"]):
                self._line(t)
        return False

    def add_task(self, description, total=None, info="", **_):
        k = len(self.tasks)
        self.tasks[k] = {"description": description, "total": total, "completed": 0, "info": info,
                         "start": time.monotonic(), "last": -1e300, "printed": None}
        self._line(self.tasks[k])
        return k

    def update(self, task, total=None, completed=None, advance=None, info=None, refresh=False, **_):
        t = self.tasks[task]
        if total is not None:
            t["total"] = total
        if completed is not None:
            t["completed"] = completed
        if advance is not None:
            t["completed"] += advance
        if info is not None:
            t["info"] = info
        if refresh or time.monotonic() - t["last"] >= LINE_SECONDS:  # refresh: a new stage, shown at once
            self._line(t)

    def advance(self, task, advance=1):
        self.update(task, advance=advance)

    def _line(self, t) -> None:
        t["last"] = time.monotonic()
        t["printed"] = (t["completed"], t["info"])
        pct = f"{100 * t['completed'] / t['total']:.1f}%  " if t["total"] else ""
        self.console.print(f"{t['description']}  {pct}{t['info']}  ({time.monotonic() - t['start']:.0f} s)",
                           markup=False, highlight=False, soft_wrap=True)


def _threads_note(t: dict) -> str:
    """The thread count of a run, and where other work on the cores lowered it."""
    if not t:
        return ""
    if t["lowest"] < t["cap"]:
        return (f"   threads {t['cap']}, down to {t['lowest']} while other work held the cores "
                "(set run.threads to fix the count)")
    return f"   threads {t['cap']}"


def _engine_note(r) -> str:
    """What the set-up time was: a compile on the first run of a scene's engine, a load after."""
    if r.engine_cached:
        return f"engine loaded from the cache + first evaluation {r.compile_time:.2f} s"
    from .engine import cache_dir

    return (f"compiling the engine for this scene + first evaluation {r.compile_time:.1f} s, "
            f"once: cached in {cache_dir()} for later runs")


def _stage(sim) -> str:
    """The progress line's text while the engine is set up."""
    return ("loading the cached engine" if sim.engine_cached
            else "compiling the engine for this scene (about half a minute, once; cached for later runs)")


def _summary(r) -> None:
    colour = {"completed": "green", "stopped": "yellow", "unstable": "red",
              "interrupted": "yellow"}.get(r.status, "red")
    lines = [
        f"[bold]run[/]           {r.outdir}",
        f"[bold]status[/]        [{colour}]{r.status}[/]" + (f"  ({r.reason})" if r.reason else ""),
        f"particles     {r.particles:,}   mean neighbours {r.mean_neighbours:.1f}",
        f"steps         {r.steps:,}   simulated time {r.time:.6g} s",
        f"wall time     {r.wall_time:.2f} s   ({_engine_note(r)}; frames and checkpoints written in "
        f"{r.output_time:.2f} s, {100 * r.output_time / max(r.wall_time, 1e-9):.1f} %)",
        f"speed         {r.particle_steps_per_second:,.0f} particle-steps/s" + _threads_note(r.threads),
        f"max CFL       {r.max_cfl:.3g}  (u_max dt / dx, bound {r.cfl_bound:g})",
        "dt limits     " + ", ".join(f"{k} {v}" for k, v in r.limit_counts.items()),
        f"energy drift  {r.energy_drift:+.3e}  (dE = {r.energy_change:+.4g} J)",
        f"momentum      |dP| = {r.momentum_drift:.3e} kg m/s",
        f"max |rho-rho0|/rho0  {r.max_density_deviation:.3e}",
    ]
    if r.probes:
        lines.append("probes        " + ", ".join(f"{k} {v} samples" for k, v in r.probes.items()))
    if r.failed_particles:
        lines.append(f"particles at fault  {r.failed_particles}")
    for w in r.warnings:
        lines.append(f"[yellow]warning[/]       {w}")
    out.print("\n".join(lines), markup=True, soft_wrap=True)


@app.command()
def resume(
    run_dir: Path = typer.Argument(..., help="a run folder holding trajectory.h5"),
    max_steps: Optional[int] = typer.Option(None, "--max-steps", min=1, help="stop after this many steps"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar"),
    ignore_config: bool = typer.Option(False, "--ignore-config", help="continue even where the folder's "
                                                                      "config.yaml was edited since the run began"),
):
    """Continue an interrupted or killed run from its last checkpoint (same result, bit for bit)."""
    from .runner import resume as resume_scene

    try:
        with _progress(quiet) as prog:
            task = prog.add_task(run_dir.name, total=None, info="resuming")

            def on_progress(p):
                prog.update(task, total=p.end_time, completed=p.time,
                            info=f"t={p.time:.4g}s step {p.step} dt={p.dt:.3g} CFL={p.cfl:.3g}")

            res = resume_scene(run_dir, max_steps=max_steps, on_progress=on_progress, ignore_config=ignore_config)
    except SphrunError as exc:
        raise _fail(exc)
    _summary(res)
    raise typer.Exit(res.exit_code)


@app.command()
def check(
    configs: List[Path] = typer.Argument(..., help="scene YAML file(s)"),
    sets: List[str] = typer.Option([], "--set", help="override a config key: KEY=VALUE"),
):
    """Validate scene(s) without running them; print what each would run.

    The initial particles are built as ``run`` builds them (after the same
    memory check), so every formula is evaluated at every particle."""
    from .runner import plan
    from .scenes import build_particles, check_memory

    for path in configs:
        try:
            cfg = _load(path, sets)
            pl = plan(cfg, str(path))
            check_memory(pl.particles, pl.bytes_per_particle + 64, str(path))
            build_particles(cfg, str(path))
        except SphrunError as exc:
            raise _fail(exc)
        h = cfg.kernel.hdx * cfg.particles.spacing
        out.print(f"[green]ok[/] {path}: {cfg.dimension}D, {pl.particles:,} particles, h = {h:.4g} m, "
                  f"{pl.walls.count} wall(s), ~{pl.particles * pl.bytes_per_particle / 2**20:.1f} MiB",
                  markup=True)
        for t in pl.spec.active_terms():
            out.print(f"    {t}")


@app.command()
def explain(
    config: Path = typer.Argument(..., help="scene YAML file"),
    sets: List[str] = typer.Option([], "--set", help="override a config key: KEY=VALUE"),
):
    """Print the model a scene runs: terms and their equations, parameters, fields, dt limits, memory."""
    from .runner import plan
    from .simulation import scene_parameters

    try:
        cfg = _load(config, sets)
        pl = plan(cfg, str(config))
    except SphrunError as exc:
        raise _fail(exc)
    spec, n = pl.spec, pl.particles
    h = cfg.kernel.hdx * cfg.particles.spacing
    out.print(f"{config}: {cfg.dimension}D, {n:,} particles, dx = {cfg.particles.spacing:g} m, h = {h:.4g} m")
    out.print("terms (paper equation: formula):")
    for name, eq, formula in spec.terms():
        out.print(f"  {name:38s} {eq:13s} {formula}")
    out.print("parameters (config key = value):")
    for term, key, value, unit in scene_parameters(cfg, spec):
        shown = f"{value:g}" if isinstance(value, float) else str(value)
        out.print(f"  {term:24s} {key} = {shown}" + (f" {unit}" if unit else ""))
    out.print("fields carried: " + ", ".join(spec.fields()))
    tm = cfg.time
    if tm.dt is not None:
        out.print(f"time step: fixed dt = {tm.dt:g} s")
    else:
        lim = [f"convective {tm.cfl:g} h/(c + |u|)max", f"force {tm.force_factor:g} sqrt(h/|a|max)"]
        if cfg.physics.viscosity is not None and cfg.physics.viscosity.nu > 0:
            lim.append(f"viscous {tm.viscous_factor:g} h^2/nu")
        lim.append(f"dt_max {tm.dt_max if tm.dt_max is not None else tm.end / 10:g} s")
        out.print("time-step limits: " + "; ".join(lim))
    out.print(f"checks: CFL u_max dt/dx <= {cfg.checks.cfl_max:g}, finite values, particles in the domain, "
              f"rho > 0" + (f", rho/rho0 within 1/{cfg.checks.density_factor:g}..{cfg.checks.density_factor:g}"
                            if cfg.checks.density_factor else "")
              + (", no fluid particle inside a wall" if any(b.boundary for b in cfg.particles.blocks) else "")
              + (", thermal energy > 0" if cfg.material.eos.kind == "ideal_gas" else "")
              + (f" (warn only: {', '.join(cfg.checks.warn)})" if cfg.checks.warn else ""))
    bpp = pl.bytes_per_particle
    out.print(f"memory: {bpp} bytes per particle, ~{n * bpp / 2**20:.1f} MiB for the particles")


@app.command()
def info(run_path: Path = typer.Argument(..., help="a run folder or its trajectory.h5")):
    """Print a run's status, provenance and frames."""
    from .io import load

    path = run_path / "trajectory.h5" if run_path.is_dir() else run_path
    if not path.exists():
        raise _fail(SphrunError(f"{run_path}: no trajectory.h5 here"))
    try:
        tr = load(path)
    except SphrunError as exc:  # a damaged file (sphrun.integrity): one line, what is wrong
        raise _fail(exc)
    out.print(f"{path}: status {tr.status}" + (f" ({tr.status_reason})" if tr.status_reason else ""))
    span = f"t = {tr.time[0]:.4g} .. {tr.time[-1]:.4g} s" if len(tr.time) else "no frame written"
    out.print(f"  {tr.dim}D, {tr.n} particles, {len(tr.time)} frames, {span}, "
              f"{len(tr.observables['time'])} steps recorded")
    for k in ("sphrun_version", "numpy_version", "numba_version", "h5py_version", "seed", "git_commit",
              "host", "command_line", "created"):
        out.print(f"  {k:15s} {tr.parameters.get(k, '')}")
    out.print("  terms: " + "; ".join(tr.terms))
    if tr.probes:
        out.print("  probes: " + ", ".join(f"{k} {len(t)} samples" for k, (t, _) in tr.probes.items()))


@app.command()
def export(
    run_path: Path = typer.Argument(..., help="a run folder or its trajectory.h5"),
    fmt: str = typer.Option("vtu", "--format", "-f", help="vtu (a .vtu per frame + frames.pvd), vtkhdf "
                                                           "(one VTKHDF 2.0 file) or csv (a .csv per frame "
                                                           "and per probe)"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="folder to write (default RUN/export)"),
):
    """Write a run's frames as plain files (VTU, VTKHDF, CSV), plus its walls as walls.vtp."""
    from .export import export as export_run

    try:
        files = export_run(run_path, fmt, output)
    except SphrunError as exc:
        raise _fail(exc)
    out.print(f"{len(files)} files in {files[0].parent}" + (f"  (open {files[0].name})" if fmt != "csv" else ""))


@app.command()
def report(
    paths: List[Path] = typer.Argument(None, help="run folders or folders of runs (default: results/)"),
    animate: bool = typer.Option(False, "--animate", help="also write animation.gif per run"),
    index: Optional[Path] = typer.Option(None, "--index", help="where to write index.md/.html"),
    colour: str = typer.Option("speed", "--colour", help="colour the snapshots by speed, pressure or density"),
    tolerance: Optional[float] = typer.Option(None, "--tolerance", help="sweeps: name the cheapest setting "
                                                                        "whose error is at most this"),
):
    """Write figures, metrics and Markdown/HTML reports for finished runs, plus an index."""
    from .report import find_maps, find_runs, report_run, write_index

    paths = paths or [Path("results")]
    sweeps = [p for p in paths if (p / "sweep.csv").is_file() or (p.name == "sweep.csv" and p.is_file())]
    if sweeps:
        from .sweep_report import print_sweep_report, report_sweep

        for p in sweeps:
            try:
                print_sweep_report(report_sweep(p if p.is_dir() else p.parent, tolerance=tolerance), out)
            except (OSError, SphrunError) as exc:
                raise _fail(exc if isinstance(exc, SphrunError) else SphrunError(f"{p}: {exc}"))
        paths = [p for p in paths if p not in sweeps]
        if not paths:
            return
    from .report import COLOURS

    if colour not in COLOURS:
        raise _fail(SphrunError(f"--colour {colour}: unknown (valid: {', '.join(COLOURS)})"))
    runs = find_runs(paths)
    if not runs:
        raise _fail(SphrunError(f"no runs (folders with trajectory.h5) under {', '.join(map(str, paths))}"))
    if index is not None:  # before the reports render, not after
        try:
            index.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _fail(SphrunError(f"--index {index}: cannot create the folder ({exc.strerror or exc})"))
    reports = []
    with _progress(False) as prog:
        task = prog.add_task("report", total=len(runs), info="")
        for r in runs:
            prog.update(task, info=str(r))
            try:
                reports.append(report_run(r, animate=animate, colour=colour))
            except (OSError, KeyError, IndexError, ValueError, SphrunError) as exc:  # damaged or frameless runs
                err.print(f"[yellow]skipped[/] {r}: {type(exc).__name__}: {exc}" if not isinstance(exc, SphrunError)
                          else f"[yellow]skipped[/] {r}: {exc}", markup=True)
            prog.advance(task)
    root = index or (paths[0] if paths[0].is_dir() else paths[0].parent)
    files = write_index(reports, root, maps=find_maps(paths))
    for rep in reports:
        out.print(f"{rep.metrics.name:20s} {rep.metrics.verdict:40s} {rep.metrics.path}/report.html")
    out.print(f"index: {files[1]}")


@app.command()
def reproduce(
    what: str = typer.Argument("paper", help="what to reproduce: paper"),
    results: Path = typer.Option(Path("results/paper"), "--results", help="output root"),
    end_scale: float = typer.Option(1.0, "--end-scale", min=1e-6, max=10.0, help="scale every end time"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace earlier runs under --results"),
    animate: bool = typer.Option(False, "--animate", help="also write animation.gif per run"),
):
    """Run all of the paper's experiments and write their reports (results/paper/index.html)."""
    from .paper import reproduce as run_all

    if what != "paper":
        raise _fail(SphrunError(f"reproduce: unknown target {what!r} (valid: paper)"))

    def on_run(cfg, label, res):
        out.print(f"{cfg.name:16s} {res.status:10s} {res.steps:7,d} steps {res.wall_time:7.2f} s  ({label})")

    try:
        reports, wall = run_all(results, end_scale=end_scale, overwrite=overwrite, animate=animate, on_run=on_run)
    except SphrunError as exc:
        raise _fail(exc)
    unstable = [r.metrics.name for r in reports if not r.metrics.stable]
    out.print(f"reproduction: {len(reports)} runs in {wall:.1f} s; index {results / 'index.html'}")
    if unstable:
        out.print(f"[red]not stable:[/] {', '.join(unstable)}", markup=True)
        raise typer.Exit(3)


@app.command()
def stability(
    config: Path = typer.Argument(..., help="scene YAML file"),
    vary: List[str] = typer.Option(..., "--vary", help="KEY=V1,V2,... (dotted key); give one or two"),
    results: Optional[Path] = typer.Option(None, "--results", help="output folder (default results/stability/NAME)"),
    max_steps: Optional[int] = typer.Option(None, "--max-steps", min=1, help="cap on steps per run"),
    sets: List[str] = typer.Option([], "--set", help="override a config key for every point: KEY=VALUE"),
):
    """Map where a scene is stable over one or two config keys (stability.csv, stability.png)."""
    from .stability import first_unstable, parse_vary, stability_map

    try:
        grid = parse_vary(vary)
        if len(grid) > 2:
            raise SphrunError("--vary: give one or two keys")
        cfg = _load(config, sets)
        out_dir = results or Path("results") / "stability" / (cfg.name or config.stem)

        def on_point(p):
            vals = " ".join(f"{k}={v}" for k, v in p.values.items())
            out.print(f"{vals:36s} {'stable' if p.stable else 'UNSTABLE':9s} max CFL {p.max_cfl:9.3g} "
                      f"drift {p.energy_drift:+.2e}  {p.reason}")

        points = stability_map(config, grid, out_dir, max_steps=max_steps, overrides=_overrides(sets),
                               on_point=on_point)
    except SphrunError as exc:
        raise _fail(exc)
    keys = list(grid)
    rows = grid[keys[1]] if len(keys) > 1 else [None]
    for r in rows:
        sub = [p for p in points if r is None or p.values[keys[1]] == r]
        v = first_unstable(sub, keys[0])
        where = f" at {keys[1]} = {r}" if r is not None else ""
        out.print(f"{keys[0]}{where}: " + (f"first unstable at {v}" if v is not None else "stable at every value"))
    out.print(f"map: {out_dir / 'stability.png'}  table: {out_dir / 'stability.csv'}")


@app.command()
def validate(
    cases: List[str] = typer.Argument(None, help="cases to run (default: all): "
                                                 + ", ".join(shipped_configs("validation"))),
    results: Path = typer.Option(Path("results/validation"), "--results", help="output root"),
    convergence: bool = typer.Option(False, "--convergence", help="also run each case's resolution "
                                                                  "ladder and fit the observed order"),
    rerun: bool = typer.Option(False, "--rerun", help="run again even where a finished run of the same "
                                                      "config exists"),
    sets: List[str] = typer.Option([], "--set", help="override a config key in every case: KEY=VALUE"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar"),
):
    """Run the validation cases, measure each against its exact solution or data, print the table."""
    from . import validation as V

    try:
        names = cases or list(V.CASES)
        for n in names:
            V.case(n)
        overrides = _overrides(sets)
        ladders = [n for n in names if convergence and V.case(n).spacings]
        ms, convs = [], []
        with _progress(quiet) as prog:
            task = prog.add_task("validate", total=len(names) + sum(len(V.case(n).spacings) for n in ladders),
                                 info="")
            for n in names:
                prog.update(task, info=n)
                ms.append(V.run_case(n, results / n, overrides, rerun=rerun))
                prog.advance(task)
            for n in ladders:
                prog.update(task, info=f"{n} convergence")
                convs.append(V.convergence(n, results / n, overrides=overrides, rerun=rerun,
                                           on_progress=None))
                prog.advance(task, len(V.case(n).spacings))
        path = V.write_report(ms, convs, results)
    except SphrunError as exc:
        raise _fail(exc)
    rows = V.table_rows(ms)
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    for r in rows:
        out.print("  ".join(c.ljust(w) for c, w in zip(r, widths)), markup=False)
    for cv in convs:
        out.print(f"{cv.case}: errors {', '.join(f'{e:.3g}' for e in cv.errors)} at dx = "
                  f"{', '.join(f'{s:g}' for s in cv.spacings)}: observed order {cv.order:.2f}")
    out.print(f"report: {path}")
    failed = [m.case for m in ms if not m.passed]
    if failed:
        err.print(f"outside tolerance: {', '.join(failed)}")
        raise typer.Exit(1)


@app.command()
def bench(
    scaling: bool = typer.Option(False, "--scaling", help="particle-count sweep (2D 1e3..1e6, 3D 1e3..3e5)"),
    quick: bool = typer.Option(False, "--quick", help="tiny scenes (a smoke test of the benchmark)"),
    threads: Optional[int] = typer.Option(None, "--threads", min=1, help="numba threads"),
    cell_size: str = typer.Option("auto", "--cell-size",
                                  help="auto (h in 3D, else 2h), support (2h) or half_support (h)"),
    precision: str = typer.Option("float64", "--precision", help="float64, or float32 particle arrays and pair loops"),
    csv_path: Path = typer.Option(Path("results/bench/bench.csv"), "--csv", help="where to write the table"),
    busy: Optional[int] = typer.Option(None, "--busy", min=0, max=64,
                                       help="start this many CPU-bound processes of its own (0: none) and "
                                            "compare the thread counts: all threads, one, and the count a "
                                            "run picks for the load"),
    terms: Optional[Path] = typer.Option(None, "--terms", help="a scene YAML: its cost per particle-step, and "
                                                               "each optional term's (the scene again with "
                                                               "that term off)"),
    sets: List[str] = typer.Option([], "--set", help="with --terms: override a config key: KEY=VALUE"),
):
    """Engine speed: us per particle-step, ns per neighbour pair, bytes per particle."""
    import numba

    from . import bench as B

    if cell_size not in ("auto", "support", "half_support"):
        raise _fail(SphrunError(f"--cell-size: must be auto, support or half_support, got {cell_size!r}"))
    if precision not in ("float64", "float32"):
        raise _fail(SphrunError(f"--precision: must be float64 or float32, got {precision!r}"))
    if threads:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    out.print(f"machine: {B.machine()}; numba threads {numba.get_num_threads()}; {precision}; cell size {cell_size}")
    if busy is not None and scaling:
        raise _fail(SphrunError("--busy: compares thread counts on the standard scenes; not with --scaling"))
    if terms is not None:
        if busy is not None or scaling:
            raise _fail(SphrunError("--terms: measures one scene's terms; not with --busy or --scaling"))
        try:
            cfg = _load(terms, sets)
            ref, costs = B.term_costs(cfg, on_line=out.print)
        except SphrunError as exc:
            raise _fail(exc)
        out.print(f"{'term':28s} {'config key':38s} {'us/p-step':>10s} {'share':>7s} {'neighbours':>10s}")
        out.print(f"{'(the whole scene)':28s} {'':38s} {ref.us_per_particle_step:10.4f} {'100 %':>7s} "
                  f"{ref.neighbours:10.1f}")
        for c in costs:
            if c.cost is None:
                out.print(f"{c.term:28s} {c.key:38s} {'-':>10s} {'':>7s}  cannot be off alone: {c.note}")
            else:
                out.print(f"{c.term:28s} {c.key:38s} {c.cost:10.4f} {100 * c.cost / c.with_term:6.1f}% "
                          f"{c.neighbours:10.1f} without it")
        B.write_term_csv(ref, costs, csv_path.with_name("terms.csv") if csv_path.name == "bench.csv" else csv_path)
        return
    if busy is not None:
        from .threads import cores

        out.print(f"{busy} busy process(es) of its own on {cores()} core(s)")
        results = B.busy_comparison(busy, quick, cell_size, precision)
    elif scaling:
        sizes2 = [1000, 10_000, 100_000, 1_000_000] if not quick else [500, 2000]
        sizes3 = [1000, 10_000, 100_000, 300_000] if not quick else [500, 2000]
        results = B.scaling(2, sizes2, cell_size, precision) + B.scaling(3, sizes3, cell_size, precision)
    else:
        results = B.standard(quick, cell_size, precision)
    out.print(f"{'scene':30s} {'particles':>10s} {'neigh':>6s} {'us/p-step':>10s} {'ns/pair':>8s} "
              f"{'steps/s':>9s} {'B/particle':>10s} {'rebuilds':>8s}")
    for r in results:
        out.print(f"{r.scene:30s} {r.particles:10,d} {r.neighbours:6.1f} {r.us_per_particle_step:10.3f} "
                  f"{r.ns_per_pair:8.2f} {r.steps_per_second:9.1f} {r.bytes_per_particle:10d} "
                  f"{r.list_rebuilds:8.0%}")
    B.write_csv(results, csv_path)
    out.print(f"table: {csv_path}")
    if scaling:
        png = csv_path.with_suffix(".png")
        B.plot_scaling(results, png)
        for dim in (2, 3):
            rs = [r.us_per_particle_step for r in results if r.dim == dim]
            out.print(f"{dim}D: max/min time per particle-step over the sweep = {max(rs) / min(rs):.2f}")
        out.print(f"plot: {png}")


@app.command()
def sweep(
    sweep_file: Path = typer.Argument(..., help="sweep YAML file (base scene, grid or points, metric)"),
    results: Path = typer.Option(Path("results/sweeps"), "--results", help="root of sweep folders (RESULTS/NAME/)"),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, help="LocalCluster worker processes "
                                                                          "(default: cores // threads)"),
    threads: int = typer.Option(1, "--threads-per-worker", min=1, help="numba threads per run"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="address of a running dask scheduler, "
                                                                      "e.g. tcp://HOST:8786"),
    scheduler_file: Optional[Path] = typer.Option(None, "--scheduler-file", help="a dask scheduler file"),
    serial: bool = typer.Option(False, "--serial", help="run in this process, one after another, without dask"),
    rerun: bool = typer.Option(False, "--rerun", help="run every point again, even those already done"),
    dry_run: bool = typer.Option(False, "--dry-run", help="validate and list the runs, run nothing"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar"),
):
    """Run a parameter sweep (sweep.csv, one folder per run) on dask.distributed; see README "Sweeps"."""
    from . import sweep as S

    try:
        sw = S.load_sweep(sweep_file)
        S.check_metric(sw)
        if dry_run:
            for r in sw.runs:
                out.print(f"{r.folder:60s} {r.particles:>10,d} particles")
            out.print(f"{len(sw.runs)} runs; results in {results / sw.name}")
            return
        if scheduler and scheduler_file:
            raise SphrunError("give --scheduler or --scheduler-file, not both")
        bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                       TextColumn("{task.fields[info]}"), TimeElapsedColumn(), console=err, disable=quiet)
        with (_ProgressLines(err) if not quiet and not err.is_terminal else bar) as prog:
            task = prog.add_task(sw.name, total=len(sw.runs), info="starting")

            def on_update(t):
                done, failed = t.count("completed", "stopped", "unstable"), t.count("failed")
                prog.update(task, completed=done + failed,
                            info=f"done {done}  failed {failed}  running {t.running}")

            outcome = S.run_sweep(sw, results, serial=serial, workers=workers, threads=threads, scheduler=scheduler,
                                  scheduler_file=scheduler_file, rerun=rerun, on_update=on_update,
                                  on_start=lambda w: prog.update(task, info=w))
    except SphrunError as exc:
        raise _fail(exc)
    _sweep_summary(outcome)
    raise typer.Exit(outcome.exit_code)


def _sweep_summary(o) -> None:
    from rich.table import Table

    from .sweep import label

    colour = {"completed": "green", "stopped": "yellow", "unstable": "red", "failed": "red", "interrupted": "yellow"}
    table = Table(title=f"sweep {o.sweep.name}", title_justify="left")
    for c in ("settings", "rep", "status", "wall [s]", "error", "reason"):
        table.add_column(c, justify="right" if c in ("rep", "wall [s]", "error") else "left")
    for r in o.rows:
        st = r["status"]
        table.add_row(label(r["values"]) or "(base)", str(r["rep"]), f"[{colour.get(st, 'white')}]{st}[/]",
                      f"{r['wall_time']:.2f}", f"{r['error']:.4g}", (r["reason"] or "")[:60])
    out.print(table)
    counts = ", ".join(f"{n} {s}" for s in ("completed", "stopped", "unstable", "failed", "interrupted")
                       if (n := o.count(s)))
    out.print(f"{len(o.rows)} runs ({counts}; {o.reused} reused from an earlier sweep) in {o.wall_time:.1f} s; "
              f"{o.workers}")
    out.print(f"table: {o.csv}   report: sphrun report {o.folder}")


@app.command()
def version():
    """Print the sphrun version (also: sphrun --version)."""
    out.print(f"sphrun {__version__}")


def _print_version(value: bool) -> None:
    if value:
        out.print(f"sphrun {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    show_version: bool = typer.Option(False, "--version", is_eager=True, callback=_print_version,
                                      help="print the sphrun version and exit"),
):
    """sphrun: batch SPH experiments (gas / stiff gas) with H5MD output."""


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        err.print("interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
