"""Running a scene end to end: the library API the CLI, tests and sweeps call.

``run(cfg, outdir)`` builds the particles and the engine, writes the resolved
config, streams frames and per-step observables into ``trajectory.h5`` (H5MD)
as it goes, checks stability every step, and ends with a :class:`RunResult`
(also written to ``summary.json``).  Nothing is lost on the way out: an
unstable step stops the run with status ``unstable`` after writing the last
good state as a final frame; SIGINT/SIGTERM stop it at the next chunk boundary
with status ``interrupted``; any other error marks the file ``failed``.
Probes (:mod:`sphrun.probes`) are sampled at t = 0 and at the first step at or
after each multiple of their interval: the run loop passes the next sample time
to the engine as a stop time, which never changes a step.
"""

from __future__ import annotations

import getpass
import json
import math
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time as _time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Optional

import h5py
import numpy as np

from . import __version__
from . import config as C
from . import h5layout as H
from . import layout as L
from .atomic import stale_temporaries
from .boundaries import Walls, build_walls
from .engine import EngineSpec, bytes_per_particle
from .simulation import Simulation, engine_spec, neighbour_list_entries
from .errors import OutputError, SphrunError
from .integrity import DAMAGE, DamagedTrajectory, reading, text, why_damaged
from .io import TrajectoryWriter, resumable, write_status
from .repair import rebuild
from .safe_yaml import parse as parse_yaml
from .probes import ProbeSampler, Schedule, check_probes
from .scenes import build_particles, check_memory, count_particles
from .threads import ThreadGovernor
from .verdict import energy_drift

EXIT_CODES = {"completed": 0, "stopped": 0, "unstable": 3, "interrupted": 130, "failed": 1}
#: a run's files (trajectory.xmf: the sidecar's name before sphrun wrote .xdmf)
OUTPUT_FILES = ("trajectory.h5", "trajectory.xdmf", "trajectory.xmf", "config.yaml", "summary.json")


@dataclass
class Progress:
    """What a progress callback is told after each chunk of steps."""

    time: float
    end_time: float
    step: int
    dt: float
    cfl: float
    particles: int
    wall: float


@dataclass
class RunResult:
    status: str                 # completed | stopped (at a step cap) | unstable | interrupted | failed
    reason: str
    exit_code: int
    outdir: Path
    particles: int
    steps: int
    time: float
    wall_time: float
    particle_steps_per_second: float
    max_cfl: float
    cfl_bound: float
    energy_drift: float         # (E_end - E_0) / scale, see sphrun.verdict.energy_drift
    energy_change: float        # E_end - E_0 [J]
    momentum_drift: float       # |P_end - P_0| [kg m/s]
    max_density_deviation: float
    mean_neighbours: float
    limit_counts: dict[str, int] = field(default_factory=dict)
    failed_step: Optional[int] = None
    failed_time: Optional[float] = None
    failed_particles: list[int] = field(default_factory=list)
    compile_time: float = 0.0   # wall time of engine set-up and the first rate evaluation
    output_time: float = 0.0    # wall time spent writing frames, checkpoints and observables while stepping
    engine_cached: bool = True  # the scene's engine was in the cache (else compile_time includes compiling it)
    warnings: list[str] = field(default_factory=list)
    probes: dict[str, int] = field(default_factory=dict)  # samples of each probe in the file
    threads: dict = field(default_factory=dict)  # numba threads: cap, lowest used, changes (sphrun.threads)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["outdir"] = str(self.outdir)
        return d


@dataclass
class ScenePlan:
    """What a scene will run, known before anything is allocated."""

    walls: Walls
    spec: EngineSpec
    particles: int
    bytes_per_particle: int


def plan(cfg: C.SceneConfig, source: str = "<config>") -> ScenePlan:
    walls = build_walls(cfg, source)
    check_probes(cfg, source)
    spec = engine_spec(cfg)
    return ScenePlan(walls, spec, count_particles(cfg, source),
                     bytes_per_particle(spec, neighbour_list_entries(cfg)))


def git_commit(path: Path) -> Optional[str]:
    """The git commit of the folder holding ``path``, if it is in a repository."""
    try:
        out = subprocess.run(["git", "-C", str(path), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance(cfg: C.SceneConfig, config_path: Optional[Path]) -> dict:
    import h5py
    import numba

    try:
        user = getpass.getuser()
    except Exception:  # noqa: BLE001 - no user database in some containers
        user = "unknown"
    where = config_path.parent if config_path else Path.cwd()
    return {
        "sphrun_version": __version__, "numpy_version": np.__version__,
        "numba_version": numba.__version__, "h5py_version": h5py.__version__,
        "python_version": platform.python_version(), "seed": cfg.seed,
        "command_line": " ".join(sys.argv), "host": platform.node(), "user": user,
        "git_commit": git_commit(where) or "", "config_path": str(config_path or ""),
        "created": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


LOCK_NAME = ".sphrun.lock"


def lock_folder(outdir: Path, what: str = "run") -> int:
    """Take the run folder's lock (``.sphrun.lock``, an exclusive flock held until
    the run ends; the kernel drops it when the process dies, so a killed run
    leaves nothing to clean up).  A folder another sphrun run or resume holds is
    an OutputError naming its process.  Returns the lock's file descriptor."""
    import fcntl

    outdir = Path(outdir)
    try:  # (check_outdir has refused a path that is not a folder)
        outdir.mkdir(parents=True, exist_ok=True)
        fd = os.open(outdir / LOCK_NAME, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | os.O_CLOEXEC,
                     0o666)
    except OSError as exc:
        raise OutputError(f"{outdir}: cannot write here ({exc.strerror or exc})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise OutputError(f"{outdir}: in use by another sphrun {what} (pid {holder}); wait for it to end or "
                          f"choose another folder with {'-o' if what == 'run' else '--results'}") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def check_outdir(outdir: Path, overwrite: bool) -> list[str]:
    """Refuse, changing nothing, a folder a run may not write: not a folder, links
    named like sphrun's files, an earlier run without ``overwrite``, or a file that
    only shares a name with sphrun's.  Returns the output files present."""
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise OutputError(f"{outdir}: exists and is not a folder")
    refuse_links(outdir)
    existing = [f for f in OUTPUT_FILES if (outdir / f).exists()]
    if existing and not overwrite:
        raise OutputError(f"{outdir}: holds an earlier run ({', '.join(existing)}); "
                          "use --overwrite or choose another folder with -o")
    for f in existing:
        if not written_by_sphrun(outdir / f):
            raise OutputError(f"{outdir / f}: not a file sphrun wrote; --overwrite replaces only sphrun's own "
                              "files: move it away or choose another folder with -o")
    return existing


def prepare_outdir(outdir: Path, overwrite: bool) -> None:
    """Create the output folder; refuse to clobber an earlier run without ``overwrite``
    (:func:`check_outdir`, again under the folder's lock).  Only sphrun's own output
    files are ever removed."""
    outdir = Path(outdir)
    existing = check_outdir(outdir, overwrite)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        for f in existing:
            (outdir / f).unlink()
        for stale in stale_temporaries(outdir, OUTPUT_FILES):  # a killed run's: never a user's name
            stale.unlink()
        fd, probe = tempfile.mkstemp(prefix=".sphrun-write-test-", dir=outdir)  # a new file of its own
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"{outdir}: cannot write here ({exc.strerror or exc})") from None


#: the first line of a run's config.yaml, by which --overwrite knows it for sphrun's
CONFIG_HEADER = "# sphrun: the resolved config of this run (every default filled in); it rebuilds the run\n"
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def written_by_sphrun(path: Path) -> bool:
    """Is this output-named file one sphrun wrote (so --overwrite may replace it)?

    trajectory.h5: an HDF5 file whose H5MD creator is sphrun, or one too damaged to
    open (a crashed run's), or an empty one (killed as it was created); the XDMF sidecar: its grid is sphrun's; config.yaml:
    it starts with :data:`CONFIG_HEADER` or is the config the run's trajectory
    holds; summary.json: a run summary's keys.  A user's file of the same name
    (a commented config, notes) is none of these."""
    name = path.name
    try:
        if name == "trajectory.h5":
            if path.stat().st_size == 0:
                return True  # killed as the file was created: nothing in it to lose
            with open(path, "rb") as fh:
                if fh.read(8) != _HDF5_SIGNATURE:
                    return False
            try:
                with h5py.File(path, "r", locking=False) as f:
                    creator = f["h5md/creator"].attrs.get("name", b"") if "h5md/creator" in f else b""
            except (OSError, KeyError, ValueError):
                return True  # HDF5, but damaged: a run that crashed
            return (creator.decode() if isinstance(creator, bytes) else str(creator)) == "sphrun"
        if name in ("trajectory.xdmf", "trajectory.xmf"):
            return '<Grid Name="sphrun"' in path.read_text(errors="replace")[:4096]
        if name == "config.yaml":
            text = path.read_text(errors="replace")
            if text.startswith(CONFIG_HEADER):
                return True
            traj = path.parent / "trajectory.h5"
            try:
                with h5py.File(traj, "r", locking=False) as f:
                    stored = f[H.CONFIG][()]
                return text == (stored.decode() if isinstance(stored, bytes) else stored)
            except (OSError, KeyError, ValueError):
                return False
        if name == "summary.json":
            data = json.loads(path.read_text(errors="replace"))
            return isinstance(data, dict) and {"status", "particle_steps_per_second", "outdir"} <= set(data)
    except (OSError, ValueError):
        return False
    return False


def refuse_links(outdir: Path) -> None:
    """Refuse a run folder where one of sphrun's file names is a symbolic link
    (dangling or not): writing that file would write through the link, outside
    the folder."""
    for f in OUTPUT_FILES:
        p = Path(outdir) / f
        if p.is_symlink():
            raise OutputError(f"{p}: is a symbolic link; sphrun does not write through links "
                              "(remove it or choose another folder with -o)")


class _StopFlag:
    """SIGINT/SIGTERM set a flag that the run loop checks between chunks."""

    def __init__(self):
        self.signum: Optional[int] = None
        self._old: dict[int, object] = {}

    def __enter__(self):
        try:
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handle)
        except ValueError:  # not in the main thread (e.g. a worker): no handlers
            self._old.clear()
        return self

    def _handle(self, signum, frame):
        if self.signum is not None:  # second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.signum = signum

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
        return False


class StoppedAtStart(OutputError):
    """SIGINT or SIGTERM during a run's start-up (the set-up, the engine's compile,
    the first evaluation), before its first frame: exit 130 / 143, one line."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.exit_code = 128 + int(signum)


class _Signalled(BaseException):
    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _StartSignals:
    """While a run starts: SIGINT and SIGTERM raise :class:`_Signalled` (the run
    loop's :class:`_StopFlag` takes over from its first step)."""

    def __enter__(self):
        self._old = {}
        self.pending = None
        try:
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._raise)
        except ValueError:  # not in the main thread
            self._old.clear()
        self._hook = sys.unraisablehook
        sys.unraisablehook = self._unraisable
        return self

    def _raise(self, signum, frame):
        self.pending = signum
        raise _Signalled(signum)

    def _unraisable(self, what) -> None:
        # raised inside a __del__ or a weakref callback (numba's and llvmlite's objects are
        # freed all through the engine's load), where Python prints the exception and drops
        # it: kept quiet here, and raised again by check()
        if not isinstance(what.exc_value, _Signalled):
            self._hook(what)

    def check(self) -> None:
        """Raise the signal whose exception Python dropped (see _unraisable)."""
        if self.pending is not None:
            raise _Signalled(self.pending)

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
        sys.unraisablehook = self._hook
        return False


def _start_stop(exc: BaseException, guard: Optional[_StartSignals] = None) -> Optional[int]:
    """The signal number of a stop during start-up (None for any other exception).

    The signal's exception may come wrapped: raised inside a callback from compiled
    code (numba unpickling the engine's constants), it surfaces as a SystemError
    whose cause it is.  Any exception after a signal ``guard`` saw counts as it."""
    seen = exc
    for _ in range(16):
        if isinstance(seen, _Signalled):
            return seen.signum
        if isinstance(seen, KeyboardInterrupt):
            return signal.SIGINT
        seen = seen.__cause__ or seen.__context__
        if seen is None:
            break
    return guard.pending if guard is not None else None


class ObsTally:
    """What the summary needs of the per-step observables, as running totals: the
    first and last rows, the largest kinetic energy and density deviation, the sum
    of the mean neighbour counts and how often each time-step limit set dt.  The
    rows themselves go to the file, so a long run's memory stays flat."""

    def __init__(self, first: np.ndarray):
        self.first = np.array(first[0], dtype=float)
        self.last = self.first.copy()
        self.rows = 0
        self.ekin_max = -math.inf
        self.rho_dev_max = -math.inf
        self.neighbours = 0.0
        self.limits = np.zeros(len(L.LIMIT_NAMES), np.int64)
        self.add(first, limits_from=1)  # the first row is the start, set by no limit

    def add(self, obs: np.ndarray, limits_from: int = 0) -> None:
        if not len(obs):
            return
        self.last = np.array(obs[-1], dtype=float)
        self.rows += len(obs)
        self.ekin_max = max(self.ekin_max, float(obs[:, L.O_EKIN].max()))
        self.rho_dev_max = max(self.rho_dev_max, float(obs[:, L.O_RHO_DEV].max()))
        self.neighbours += float(obs[:, L.O_NEIGHBOURS].sum())
        self.limits += np.bincount(obs[limits_from:, L.O_LIMIT].astype(int),
                                   minlength=len(L.LIMIT_NAMES))[:len(L.LIMIT_NAMES)]

    def energy_metrics(self) -> tuple[float, float, float, float]:
        """(relative drift, change [J], |dP|, max |rho - rho0|/rho0) over every row."""
        ends = np.stack([self.first, self.last])
        drift, de = energy_drift(ends[:, L.O_EKIN], ends[:, L.O_ETHERM], ends[:, L.O_EPOT],
                                 ekin_max=self.ekin_max)
        dp = float(np.linalg.norm(self.last[L.O_MOM:L.O_MOM + 3] - self.first[L.O_MOM:L.O_MOM + 3]))
        return drift, de, dp, self.rho_dev_max


class DiskFull(OutputError):
    """The disk holds less than the next frame and checkpoint need: the run stops before writing."""


def check_room(writer: TrajectoryWriter, state_bytes: int, sim: Simulation) -> None:
    """Stop the run (DiskFull) before a write the disk has no room for.  HDF5 does
    not survive a full disk in the middle of a flush (the file's metadata is left
    half written and the file unreadable), so the room is checked first: what was
    written stays readable and resumable once space is freed."""
    folder = writer.path.parent
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return
    need = writer.room_needed(state_bytes)
    if free < need:
        raise DiskFull(f"{folder}: disk full: {free / 2**20:.1f} MiB free, the next frame and checkpoint need up "
                       f"to {need / 2**20:.1f} MiB; the run stopped at step {sim.step}, t = {sim.time:.6g} s, its "
                       f"frames so far intact: free space and `sphrun resume {folder}`")


class _Stopwatch:
    """``with watch:`` adds the block's wall time to ``watch.seconds``."""

    def __init__(self) -> None:
        self.seconds = 0.0

    def __enter__(self) -> None:
        self._t0 = _time.perf_counter()

    def __exit__(self, *exc) -> None:
        self.seconds += _time.perf_counter() - self._t0


def _frame_with_checkpoint(writer: TrajectoryWriter, sim: Simulation) -> None:
    """A frame and the checkpoint that goes with it (valid once both are flushed),
    after checking the disk has room for them (:func:`check_room`)."""
    arrays, attrs = sim.checkpoint()
    check_room(writer, sum(a.nbytes for a in arrays.values()), sim)
    slot = writer.write_checkpoint(arrays, attrs)
    writer.write_frame(sim.step, sim.time, sim.frame())
    writer.commit_checkpoint(slot)


def _sample_probes(writer: TrajectoryWriter, sim: Simulation, sampler: Optional[ProbeSampler],
                   which: list[int]) -> None:
    """Sample the probes ``which`` in the current state and hand the values to the writer."""
    if sampler is None or not which:
        return
    for j, value in zip(which, sampler(sim, which)):
        writer.append_probe(sampler.specs[j].name, sim.step, sim.time, value)


def _probe_sampler(cfg: C.SceneConfig, sim: Simulation, writer: TrajectoryWriter,
                   source: str) -> Optional[ProbeSampler]:
    """The run's probe sampler (None without probes); creates the probes' groups in the file."""
    if not cfg.probes:
        return None
    sampler = ProbeSampler(cfg, h=sim.h, source=source)
    writer.add_probes(sampler.specs, sampler.h)
    return sampler


def run(cfg: C.SceneConfig, outdir: str | Path, *, overwrite: bool = False,
        max_steps: Optional[int] = None, source: str = "<config>",
        config_path: Optional[Path] = None,
        on_progress: Optional[Callable[[Progress], None]] = None,
        on_start: Optional[Callable[[Simulation], None]] = None,
        on_warning: Optional[Callable[[str], None]] = None,
        chunk_seconds: float = 0.2) -> RunResult:
    """Run a scene and write its results into ``outdir``."""
    t_wall0 = _time.perf_counter()
    outdir = Path(outdir)
    pl = plan(cfg, source)
    walls = pl.walls
    check_memory(pl.particles, pl.bytes_per_particle + 64, source)
    particles = build_particles(cfg, source)
    check_outdir(outdir, overwrite)  # a refusal leaves the folder as it was, without a lock file
    lock = lock_folder(outdir)  # before anything in the folder is replaced; then checked again
    try:
        return _run_locked(cfg, outdir, overwrite, max_steps, source, config_path, on_progress, on_start,
                           on_warning, chunk_seconds, particles, walls, t_wall0)
    finally:
        os.close(lock)


def check_room_to_start(outdir: Path, cfg: C.SceneConfig, n: int) -> None:
    """Refuse (DiskFull) a run whose folder has no room for its file, first frame and
    checkpoint, before anything is written there: HDF5 creating a file on a disk
    that fills under it leaves errors in its finalisers and can crash the process
    at exit.  The need is 4 MiB (the file's metadata, the config) and
    8 (8 D + 12) bytes a particle (a frame's fields and the engine state, a little
    over either)."""
    try:
        free = shutil.disk_usage(outdir).free
    except OSError:
        return
    need = (4 << 20) + 8 * (8 * cfg.dimension + 12) * n
    if free < need:
        raise DiskFull(f"{outdir}: disk full: {free / 2**20:.1f} MiB free, the run's file, first frame and "
                       f"checkpoint need about {need / 2**20:.1f} MiB; nothing written: free space and run it again")


def _run_locked(cfg, outdir, overwrite, max_steps, source, config_path, on_progress, on_start, on_warning,
                chunk_seconds, particles, walls, t_wall0) -> RunResult:
    prepare_outdir(outdir, overwrite)
    check_room_to_start(outdir, cfg, particles.n)
    governor = ThreadGovernor(cfg.run.threads)  # run.threads, or the free cores; its first look spans the set-up
    cfg_text = C.dump_config(cfg)
    (outdir / "config.yaml").write_text(CONFIG_HEADER + cfg_text)

    with _StartSignals() as start_signals:
        try:
            sim = Simulation(cfg, particles, walls=walls, source=source)
            writer = TrajectoryWriter(
                outdir / "trajectory.h5", dim=cfg.dimension, mass=particles.mass, domain_lo=cfg.domain.lo,
                domain_hi=cfg.domain.hi, fields=sim.frame_fields(), config_text=cfg_text,
                terms=sim.spec.active_terms(),
                provenance={**provenance(cfg, config_path), "fluid_particles": particles.fluid},
                creator_version=__version__, periodic=cfg.domain.periodic,
            )
            start_signals.check()
        except (OverflowError, ZeroDivisionError) as exc:
            raise SphrunError(f"{source}: scene parameters overflow float64 ({exc}); check the magnitudes of "
                              "particles.spacing, material and physics values") from None
        except BaseException as exc:
            signum = _start_stop(exc, start_signals)
            if signum is None:
                raise
            name = signal.Signals(signum).name
            if (outdir / "trajectory.h5").exists():  # made whole (renamed into place) just before the signal
                reason = f"stopped by {name} during the engine's start-up, before the first frame"
                write_status(outdir / "trajectory.h5", "interrupted", reason, 0, 0.0)
                raise StoppedAtStart(f"{outdir}: {reason}; nothing to resume: run it again with --overwrite",
                                     signum) from None
            raise StoppedAtStart(f"{outdir}: stopped by {name} while the run was set up, before any frame; "
                                 "run it again (--overwrite)", signum) from None
        try:
            if on_start is not None:   # (inside: a signal can land in the caller's progress line too)
                on_start(sim)
            sampler = _probe_sampler(cfg, sim, writer, source)
            t0 = _time.perf_counter()
            rep = sim.initialize()
            compile_time = _time.perf_counter() - t0
            writer.append_observables(0, rep.obs)
            _sample_probes(writer, sim, sampler, list(range(len(cfg.probes))))  # t = 0
            start_signals.check()
            _frame_with_checkpoint(writer, sim)
        except OSError as exc:
            _mark_failed(writer, exc, sim)
            raise OutputError(f"{outdir}: writing failed ({exc.strerror or exc})") from None
        except BaseException as exc:
            signum = _start_stop(exc, start_signals)
            if signum is None:
                _mark_failed(writer, exc, sim)
                raise
            name = signal.Signals(signum).name
            reason = f"stopped by {name} during the engine's start-up, before the first frame"
            try:
                writer.set_status("interrupted", reason, 0, 0.0)
            finally:
                writer.close()
            raise StoppedAtStart(f"{outdir}: {reason}; nothing to resume: run it again with --overwrite",
                                 signum) from None
    warnings = []
    if cfg.time.dt is not None:
        o = rep.obs[0]
        conv = cfg.time.cfl * sim.h / max(o[L.O_CMAX] + o[L.O_UMAX], 1e-300)
        if cfg.time.dt > conv:
            warnings.append(f"time.dt = {cfg.time.dt:g} s exceeds the convective limit {conv:.3g} s "
                            f"(cfl {cfg.time.cfl:g} h / (c + |u|)max) at t = 0")
    for w in warnings:
        if on_warning is not None:
            on_warning(w)
    initial = None
    warned = {L.CHECK_KEYS[k] for k in cfg.checks.warn}
    if rep.status != L.S_OK and rep.status in warned:  # a check set to warn warns at t = 0 too
        warnings.append(f"{L.STATUS_NAMES[rep.status]}: in the initial state, particle "
                        f"{int(sim.ids[rep.particle])} (check set to warn)")
    elif rep.status != L.S_OK:
        initial = ("unstable", f"initial state: {L.STATUS_NAMES[rep.status]}",
                   {"step": 0, "time": 0.0, "particles": [int(sim.ids[rep.particle])]})
    return _drive(cfg, sim, writer, outdir, rep.obs, t_wall0, compile_time, max_steps, on_progress,
                  chunk_seconds, initial, warnings, sampler, governor)


def resume(run_dir: str | Path, *, max_steps: Optional[int] = None,
           on_progress: Optional[Callable[[Progress], None]] = None, chunk_seconds: float = 0.2,
           expect_config: Optional[str] = None, ignore_config: bool = False) -> RunResult:
    """Continue a run from the last checkpoint in its trajectory file.

    The checkpoint holds the engine state exactly (particle order included), so
    the continued run writes the same frames, bit for bit, as a run that was
    never stopped.  Frames, observables and probe samples after the checkpoint are
    dropped; the probes' schedule follows from the checkpoint's time.

    The run continues with the config it started with (the trajectory's copy).
    Unless ``ignore_config``, a folder config.yaml edited since, or an
    ``expect_config`` (the resolved config of ``sphrun run CONFIG --resume``) that
    differs from it, is refused, naming the keys that differ."""
    t_wall0 = _time.perf_counter()
    run_dir = Path(run_dir)
    path = run_dir / "trajectory.h5"
    refuse_links(run_dir)
    if not path.exists():
        raise OutputError(f"{run_dir}: no trajectory.h5 to resume")
    lock = lock_folder(run_dir)
    try:
        return _resume_locked(run_dir, path, max_steps, on_progress, chunk_seconds, t_wall0, expect_config,
                              ignore_config)
    finally:
        os.close(lock)


def config_changes(before: str, after: str) -> list[str]:
    """The dotted keys whose values differ between two configs' YAML texts."""
    def flat(d, pre=""):
        out = {}
        if isinstance(d, dict):
            for k, v in d.items():
                out.update(flat(v, f"{pre}{k}."))
        elif isinstance(d, list):
            for i, v in enumerate(d):
                out.update(flat(v, f"{pre}{i}."))
        else:
            out[pre[:-1]] = d
        return out

    a, b = flat(parse_yaml(before)), flat(parse_yaml(after))
    same_result = {"run.threads"}  # the files are the same with any thread count
    return sorted(k for k in (set(a) | set(b)) - same_result if a.get(k, "<absent>") != b.get(k, "<absent>"))


def _check_same_config(run_dir: Path, cfg_text: str, expect_config: Optional[str]) -> None:
    """Refuse to resume where the config given, or the folder's config.yaml, is not the run's."""
    folder = run_dir / "config.yaml"
    checks = []
    if expect_config is not None:
        checks.append(("the config given", expect_config))
    if folder.is_file() and not folder.is_symlink():
        text = folder.read_text(errors="replace")
        checks.append((str(folder), text[len(CONFIG_HEADER):] if text.startswith(CONFIG_HEADER) else text))
    for what, text in checks:
        if text == cfg_text:
            continue
        try:
            keys = config_changes(cfg_text, text)
        except Exception:  # noqa: BLE001 - an unreadable edit: it differs, key unknown
            keys = ["(not readable YAML)"]
        if not keys:
            continue  # the same values, written differently
        shown = ", ".join(keys[:5]) + (f" and {len(keys) - 5} more" if len(keys) > 5 else "")
        raise OutputError(f"{run_dir}: {what} differs from the config the run started with ({shown}); resume "
                          "continues the run as it started: restore it, pass --ignore-config to resume anyway, "
                          "or start anew with --overwrite")


def _resume_locked(run_dir: Path, path: Path, max_steps, on_progress, chunk_seconds, t_wall0,
                   expect_config: Optional[str] = None, ignore_config: bool = False) -> RunResult:
    # everything is checked read-only first: a refused resume leaves the file as it was
    for stale in stale_temporaries(run_dir, (path.name,)):  # a rebuild a kill cut short
        stale.unlink()
    rebuilt, notes = None, []
    try:
        arrays, attrs, cfg_text, scene, completed = _resumable_state(path, path)
    except DamagedTrajectory as damage:
        rebuilt, (arrays, attrs, cfg_text, scene, completed) = _rebuilt(path, damage)
        notes.append(f"{path.name} was damaged ({damage.why}), most likely by a kill while its metadata was "
                     "being written; rebuilt from its data, which was whole, with its XDMF links made again")
    try:
        source = str(run_dir / "config.yaml")
        if not ignore_config:
            _check_same_config(run_dir, cfg_text, expect_config)
        cfg = C.parse_config(scene, source)
        if attrs["time"] >= cfg.time.end * (1 - 1e-12) and completed:
            raise OutputError(f"{run_dir}: the run has reached its end time; nothing to resume")
        if rebuilt is not None:  # the resume goes ahead: the rebuilt file takes the damaged one's place
            os.replace(rebuilt, path)
            rebuilt = None
    finally:
        if rebuilt is not None:
            rebuilt.unlink(missing_ok=True)
    # at its end but not marked completed (killed between the last checkpoint and the final
    # status): the run loop below ends at once and writes the status and summary
    governor = ThreadGovernor(cfg.run.threads)
    with _StartSignals() as start_signals:
        try:
            sim = Simulation(cfg, build_particles(cfg, source), source=source)
            t0 = _time.perf_counter()
            sim.initialize()
            compile_time = _time.perf_counter() - t0
            start_signals.check()
        except BaseException as exc:
            signum = _start_stop(exc, start_signals)
            if signum is None:
                raise
            raise StoppedAtStart(f"{run_dir}: resume stopped by {signal.Signals(signum).name} during the "
                                 "engine's start-up; the file is as it was: resume it again", signum) from None
    with reading(path, "resume"):
        sim.restore(arrays, attrs)
        writer = TrajectoryWriter.reopen(path)
    try:
        with reading(path, "resume"):
            obs_before = writer.read_observables()
        sim.raise_energy_scale(float(obs_before[:, L.O_EKIN].max()))
        sampler = _probe_sampler(cfg, sim, writer, source)
        with reading(path, "resume"):   # the first write: damage the checks did not see shows here
            writer.set_status("running", f"resumed at step {sim.step}, t = {sim.time:.6g} s")
    except BaseException:
        writer.close()
        raise
    return _drive(cfg, sim, writer, run_dir, obs_before, t_wall0, compile_time, max_steps, on_progress,
                  chunk_seconds, None, notes, sampler, governor)


def _resumable_state(path: Path, shown: Path) -> tuple[dict, dict, str, dict, bool]:
    """(checkpoint arrays, their attributes, the run's config text and its parsed
    scene, whether it is marked completed) of the trajectory at ``path``, read-only, once it is found
    whole enough to continue (:func:`sphrun.io.resumable`); DamagedTrajectory
    naming ``shown`` otherwise."""
    with reading(shown, "resume"), h5py.File(path, "r") as f:
        arrays, attrs = resumable(f, shown)
        cfg_text = text(f[H.CONFIG][()], H.CONFIG)
        scene = parse_yaml(cfg_text)
        completed = text(f[H.PARAMETERS].attrs.get(H.STATUS, ""), "the status") == "completed"
    return arrays, attrs, cfg_text, scene, completed


def _rebuilt(path: Path, damage: DamagedTrajectory) -> tuple[Path, tuple[dict, dict, str, dict, bool]]:
    """The damaged trajectory at ``path`` rebuilt into a temporary file beside it
    (:func:`sphrun.repair.rebuild`: every object but the XDMF links copied) and
    found whole (:func:`_resumable_state`): its path and state.  Where the copy
    cannot be made or is not whole, the damage is in the data: one
    DamagedTrajectory line saying so, and no temporary file left."""
    try:
        tmp = rebuild(path)
    except DAMAGE as exc:
        why = why_damaged(exc)
    else:
        try:
            return tmp, _resumable_state(tmp, path)
        except BaseException as exc:
            tmp.unlink(missing_ok=True)
            if not isinstance(exc, DamagedTrajectory):
                raise
            why = exc.why
    what = "that is not mended" if why == damage.why else f"it is not whole either ({why})"
    raise DamagedTrajectory(f"{damage}; rebuilt from its data, {what}: the run cannot be continued, run it "
                            "again with --overwrite", damage.why) from None


def _drive(cfg, sim: Simulation, writer: TrajectoryWriter, outdir: Path, obs_before: np.ndarray,
           t_wall0: float, compile_time: float, max_steps, on_progress, chunk_seconds, initial,
           warnings: list[str], sampler: Optional[ProbeSampler], governor: ThreadGovernor) -> RunResult:
    """The run loop: chunks of compiled steps between frames, checks, signals, summary.

    Each chunk stops at the next frame time or the next probe time, whichever
    comes first (the engine stops at the first step at or past it: the steps are
    the same with or without probes).  Before each chunk the governor may change
    the thread count to the cores other work leaves free (sphrun.threads); the
    steps are the same with any count."""
    t_end = cfg.time.end
    step_limit = min(x for x in (max_steps, cfg.time.max_steps, 2**62) if x is not None)
    frame_times = [t_end * k / cfg.output.frames for k in range(1, cfg.output.frames + 1)]
    status, reason = "running", ""
    signum = signal.SIGINT
    failed = {"step": None, "time": None, "particles": []}
    if initial is not None:
        status, reason, failed = initial
    tally = ObsTally(obs_before)
    max_cfl = float(obs_before[:, L.O_CFL].max())
    step0 = sim.step
    schedule = Schedule(sampler.specs if sampler is not None else [], sim.time)
    output = _Stopwatch()
    t_run0 = _time.perf_counter()
    try:
        with _StopFlag() as stop:
            fi = 0
            chunk = 8
            while status == "running":
                if sim.step >= step_limit:
                    status = "stopped"
                    by_cli = max_steps is not None and step_limit == max_steps
                    reason = (f"at the step cap {'--max-steps' if by_cli else 'time.max_steps'} = {step_limit}, "
                              f"t = {sim.time:.6g} of {t_end:g} s"
                              + ("; `sphrun resume` continues it from its last frame" if by_cli else ""))
                    break
                if sim.time >= t_end * (1 - 1e-12):
                    status = "completed"
                    break
                while fi < len(frame_times) - 1 and sim.time >= frame_times[fi] * (1 - 1e-12):
                    fi += 1
                good = sim.frame()
                good_step, good_time = sim.step, sim.time
                governor.update(force=sim.step == step0)
                tc = _time.perf_counter()
                rep = sim.advance(min(frame_times[fi], schedule.next_time()), min(chunk, step_limit - sim.step))
                elapsed = _time.perf_counter() - tc
                # adapt the chunk so the progress display and Ctrl-C stay responsive
                if rep.steps:
                    per_step = elapsed / rep.steps
                    chunk = int(max(1, min(sim.obs.shape[0], chunk_seconds / max(per_step, 1e-9))))
                with output:
                    writer.append_observables(sim.step - rep.steps + 1, rep.obs)
                tally.add(rep.obs)
                if rep.steps:
                    max_cfl = max(max_cfl, float(rep.obs[:, L.O_CFL].max()))
                if rep.status != L.S_OK:
                    status = "unstable"
                    pid = int(sim.ids[rep.particle]) if rep.particle >= 0 else -1
                    reason = (f"{L.STATUS_NAMES[rep.status]} at step {sim.step}, t = {sim.time:.6g} s"
                              + (f", particle {pid}" if pid >= 0 else ""))
                    if rep.status == L.S_CFL:
                        reason += f" (CFL {rep.obs[-1, L.O_CFL]:.3g} > {cfg.checks.cfl_max:g})"
                    failed = {"step": sim.step, "time": sim.time, "particles": [pid] if pid >= 0 else []}
                    if good_step > int(writer._step[-1]):
                        with output:
                            writer.write_frame(good_step, good_time, good)  # last good state
                    break
                _sample_probes(writer, sim, sampler, schedule.due(sim.time))  # before the checkpoint
                if sim.time >= frame_times[fi] * (1 - 1e-12):
                    with output:
                        _frame_with_checkpoint(writer, sim)
                    if fi == len(frame_times) - 1:
                        status = "completed"
                if on_progress is not None:
                    on_progress(Progress(sim.time, t_end, sim.step, float(rep.obs[-1, L.O_DT]) if rep.steps
                                         else sim.dt_next, float(rep.obs[-1, L.O_CFL]) if rep.steps else 0.0,
                                         sim.n, _time.perf_counter() - t_run0))
                if stop.signum is not None and status == "running":
                    status = "interrupted"
                    reason = f"stopped by {signal.Signals(stop.signum).name} at step {sim.step}, t = {sim.time:.6g} s"
                    signum = stop.signum
                    if sim.step > int(writer._step[-1]):
                        with output:
                            _frame_with_checkpoint(writer, sim)
        run_wall = _time.perf_counter() - t_run0
    except KeyboardInterrupt:
        status, reason = "interrupted", f"stopped by SIGINT at step {sim.step}"
        run_wall = _time.perf_counter() - t_run0
    except (OSError, KeyError) as exc:
        if isinstance(exc, KeyError) and not str(exc).startswith("'Unable to"):
            _mark_failed(writer, exc, sim)
            raise  # not h5py's: a defect, with its traceback
        _mark_failed(writer, exc, sim)  # h5py's KeyError: an object of the file found damaged while writing
        why = exc.strerror or exc if isinstance(exc, OSError) else exc.args[0]
        raise OutputError(f"{outdir}: writing failed at step {sim.step} ({why}); "
                          f"the file is marked failed, resume it with `sphrun resume {outdir}`") from None
    except BaseException as exc:
        _mark_failed(writer, exc, sim)
        raise
    finally:
        governor.restore()
    drift, de, dp, rdev = tally.energy_metrics()
    counts = tally.limits
    exit_code = 128 + int(signum) if status == "interrupted" else EXIT_CODES[status]
    for code in range(1, L.N_STATUS):
        count, t_first, who = sim.warnings[code]
        if count:
            pid = f", first particle {int(who)}" if who >= 0 else ""
            warnings.append(f"{L.STATUS_NAMES[code]}: {int(count)} step(s), first at t = {t_first:.6g} s{pid} "
                            "(check set to warn)")
    capped = int(sim.counters[L.C_HCAPPED])
    if capped:
        warnings.append(f"smoothing length held at its cap kernel.h_max = {sim.h_max:.6g} m: {capped} "
                        "particle-step(s) (the density cannot fall below m W(0) there; raise kernel.h_max)")
    steps_here = sim.step - step0
    result = RunResult(
        status=status, reason=reason, exit_code=exit_code, outdir=outdir, particles=sim.n,
        steps=sim.step, time=sim.time, wall_time=_time.perf_counter() - t_wall0,
        particle_steps_per_second=sim.n * steps_here / run_wall if run_wall > 0 and steps_here else 0.0,
        max_cfl=max_cfl, cfl_bound=cfg.checks.cfl_max, energy_drift=float(drift), energy_change=float(de),
        momentum_drift=dp, max_density_deviation=rdev,
        mean_neighbours=tally.neighbours / tally.rows,
        limit_counts={L.LIMIT_NAMES[k]: int(c) for k, c in enumerate(counts) if c},
        failed_step=failed["step"], failed_time=failed["time"], failed_particles=failed["particles"],
        compile_time=compile_time, output_time=output.seconds, engine_cached=sim.engine_cached, warnings=warnings,
        probes=writer.probe_counts(), threads=governor.summary(),
    )
    writer.set_status(status, reason, failed["step"] if failed["step"] is not None else sim.step,
                      failed["time"] if failed["time"] is not None else sim.time,
                      np.asarray(failed["particles"], np.int64))
    summary = result.to_dict()
    writer.set_summary({**{k: v for k, v in summary.items() if not isinstance(v, (list, dict)) and v is not None},
                        "warnings": summary["warnings"]})
    writer.close()
    (outdir / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    return result


def _mark_failed(writer: TrajectoryWriter, exc: BaseException, sim: Simulation) -> None:
    """Best effort: record the failure in the file (the disk may be full) and close it."""
    try:
        writer.set_status("failed", f"{type(exc).__name__}: {exc}", sim.step, sim.time)
    except Exception:  # noqa: BLE001 - nothing more can be done for the file
        pass
    try:
        writer.close()
    except Exception:  # noqa: BLE001
        pass


def _json_default(v):
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v) if math.isfinite(v) else None
    return str(v)


def default_outdir(cfg: C.SceneConfig, results: str | Path = "results") -> Path:
    return Path(results) / (cfg.name or "run")

