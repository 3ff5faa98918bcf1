"""One run of a sweep, as a dask worker (or the sweep's own process) runs it.

:func:`make_task` packs what a run needs into plain data; :func:`run_one`
runs it, measures its metric and returns its row, also written to
``row.json`` in the run's folder.  :class:`PeakRSS` measures the run's peak
memory.
"""

from __future__ import annotations

import copy
import math
import os
import platform
import sys
import time as _time
from pathlib import Path

from ..config import parse_config
from ..errors import one_line
from .metrics import resolve_metric
from .schema import Sweep, SweepRun
from .table import base_row, write_row_json


def make_task(sweep: Sweep, r: SweepRun, folder: Path, threads: int) -> dict:
    """What a worker needs for one run: plain data, no file of the sweep's needed on the worker."""
    return {"row": base_row(sweep, r), "config": r.config, "outdir": str((folder / r.folder).resolve()),
            "max_steps": sweep.spec.max_steps, "metric": sweep.metric, "search_path": sweep.search_path,
            "threads": threads, "source": f"{sweep.path}: {r.slug}", "config_path": str(r.base)}


def exc_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return one_line(f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": "))


def _in_dask_worker() -> bool:
    """Whether this runs in a dask worker's task (not in the sweep's own process)."""
    dist = sys.modules.get("distributed")
    if dist is None:
        return False
    try:
        dist.get_worker()
    except ValueError:
        return False
    return True


def _no_named_semaphore() -> None:
    """Before numba starts its threads in a dask worker: a no-op in place of the
    lock numba guards that start with.  Where processes start by fork or the fork
    server, numba takes a multiprocessing RLock, a named POSIX semaphore
    registered with multiprocessing's resource tracker.  A worker that the
    cluster kills (a sweep interrupted while it runs) never releases it, and the
    tracker then warns of "leaked semaphore objects" on the sweep's stderr.  In
    a worker the lock guards nothing another process shares: the worker makes
    its own after the fork server forked it, and starts no process that would
    inherit it (an engine compile starts fresh interpreters).  numba's thread
    lock still serialises the start within the worker.  Where numba has no such
    attribute (another version), nothing changes."""
    try:
        from numba.np.ufunc import parallel
    except ImportError:
        return
    if getattr(parallel, "_backend_init_process_lock", 0) is None and hasattr(parallel, "_nop"):
        parallel._backend_init_process_lock = parallel._nop()


class PeakRSS:
    """Peak increase of this process's resident memory while the block runs [MiB].

    RSS is sampled every ``interval`` s by a thread; when the block raises the
    process's high-water mark (``ru_maxrss``), that exact peak is used.  It
    counts everything the run allocates (particles, engine buffers, HDF5), and
    on a worker's first run of an engine variant also numba's compilation."""

    def __init__(self, interval: float = 0.01):
        self.interval = interval
        self.mib = math.nan

    @staticmethod
    def _rss() -> int:
        try:
            with open("/proc/self/statm") as f:
                return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, IndexError, AttributeError):
            return 0

    @staticmethod
    def _maxrss() -> int:
        try:
            import resource

            m = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        except (ImportError, OSError):
            return 0
        return m if sys.platform == "darwin" else m * 1024

    def _sample(self):
        while not self._done.wait(self.interval):
            self._peak = max(self._peak, self._rss())

    def __enter__(self):
        import threading

        self._rss0 = self._peak = self._rss()
        self._max0 = self._maxrss()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._done.set()
        self._thread.join()
        peak = max(self._peak, self._rss())
        max1 = self._maxrss()
        if max1 > self._max0:
            peak = max(peak, max1)
        self.mib = max(0, peak - self._rss0) / 2**20 if self._rss0 else math.nan
        return False


def run_one(task: dict) -> dict:
    """Run one point of a sweep and return its row (also written to row.json in its folder).

    Runs in a dask worker or in-process.  numba gets ``task["threads"]``
    threads, so one-thread workers, one per core, don't oversubscribe the
    machine.  ``peak_rss_mib``: see :class:`PeakRSS`.  Any exception becomes
    status ``failed`` with its one-line message."""
    import numba

    from ..runner import run

    row = dict(task["row"])
    row["values"] = dict(row["values"])
    outdir = Path(task["outdir"])
    t0 = _time.perf_counter()
    row["host"] = f"{platform.node()}:{os.getpid()}"
    try:
        threads = max(1, min(int(task["threads"]), numba.config.NUMBA_NUM_THREADS))
        if _in_dask_worker():
            _no_named_semaphore()
        numba.set_num_threads(threads)
        data = copy.deepcopy(task["config"])
        data.setdefault("run", {})["threads"] = threads
        cfg = parse_config(data, task["source"])
        mem = PeakRSS()
        try:
            with mem:
                res = run(cfg, outdir, overwrite=True, max_steps=task["max_steps"], source=task["source"],
                          config_path=Path(task["config_path"]))
        finally:
            row["peak_rss_mib"] = mem.mib
        row.update(status=res.status, reason=one_line(res.reason), particles=res.particles, steps=res.steps,
                   sim_time=res.time, max_cfl=res.max_cfl, energy_drift=res.energy_drift,
                   wall_time=res.wall_time, compile_time=res.compile_time,
                   particle_steps_per_second=res.particle_steps_per_second)
        if res.status == "completed" and task["metric"]:
            try:
                m = resolve_metric(task["metric"], task["search_path"])(outdir)
                row.update(error=m["error"], tolerance=m["tolerance"], passed=m["passed"])
                if m["details"]:
                    row["details"] = m["details"]
            except Exception as exc:  # noqa: BLE001 - a metric that fails is a failed row
                row.update(status="failed", reason=f"metric {task['metric']}: {exc_line(exc)}")
    except Exception as exc:  # noqa: BLE001 - a run that raises is a failed row, never dropped
        row.update(status="failed", reason=exc_line(exc), wall_time=_time.perf_counter() - t0)
    if row["status"] != "interrupted":
        write_row_json(outdir, row)
    return row
