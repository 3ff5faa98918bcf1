"""Running a sweep: serially in this process, or on dask.distributed.

:func:`run_sweep` reuses the rows of runs that are done, runs the rest (in
this process, on an existing dask scheduler, or on a new ``LocalCluster``),
keeps ``sweep.csv`` up to date as rows arrive and turns Ctrl-C or SIGTERM
into rows marked ``interrupted``.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time as _time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

from ..atomic import replace_text
from ..errors import SphrunError
from .metrics import check_metric
from .points import digest
from .schema import Sweep
from .table import Table, json_safe, read_row_json, write_row_json
from .worker import exc_line, make_task, run_one

#: Statuses whose rows a restarted sweep reuses.
DONE = ("completed", "stopped", "unstable")
DEFAULT_RESULTS = Path("results/sweeps")


@dataclass
class SweepOutcome:
    sweep: Sweep
    folder: Path
    rows: list[dict]
    reused: int = 0
    interrupted: bool = False
    signum: int = 0
    workers: str = ""
    wall_time: float = 0.0

    @property
    def csv(self) -> Path:
        return self.folder / "sweep.csv"

    def count(self, *statuses: str) -> int:
        return sum(r["status"] in statuses for r in self.rows)

    @property
    def exit_code(self) -> int:
        """130/143 interrupted, 1 if a run failed, else 0 (unstable points are data, not errors)."""
        if self.interrupted:
            return 128 + (self.signum or signal.SIGINT)
        return 1 if self.count("failed") else 0


def _connect(scheduler: Optional[str], scheduler_file: Optional[Path]):
    from distributed import Client

    if scheduler_file is not None and not Path(scheduler_file).is_file():
        raise SphrunError(f"--scheduler-file {scheduler_file}: no such file (start the scheduler with "
                          f"`dask scheduler --scheduler-file {scheduler_file}`)")
    try:
        if scheduler_file is not None:
            return Client(scheduler_file=str(scheduler_file), timeout="20s")
        return Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        what = f"--scheduler-file {scheduler_file}" if scheduler_file is not None else f"scheduler {scheduler}"
        raise SphrunError(f"cannot connect to the dask {what} ({exc_line(exc)})") from None


def default_workers(threads: int = 1) -> int:
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    return max(1, cores // max(1, threads))


def run_sweep(sweep: Sweep, results: str | Path = DEFAULT_RESULTS, *, serial: bool = False,
              workers: Optional[int] = None, threads: int = 1, scheduler: Optional[str] = None,
              scheduler_file: Optional[Path] = None, rerun: bool = False,
              on_update: Optional[Callable[[Table], None]] = None,
              on_start: Optional[Callable[[str], None]] = None) -> SweepOutcome:
    """Run every run of the sweep that has no reusable row; return all rows.

    Where: ``serial`` in this process; else the dask scheduler at ``scheduler``
    (or ``scheduler_file``, or ``$DASK_SCHEDULER_ADDRESS``); else a
    ``LocalCluster`` of ``workers`` one-thread processes (default: cores //
    threads).  ``threads``: numba threads per run.  Ctrl-C (or SIGTERM) cancels
    what has not finished, marks it ``interrupted`` and returns."""
    check_metric(sweep)
    t0 = _time.perf_counter()
    folder = Path(results) / sweep.name
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SphrunError(f"{folder}: cannot create the sweep folder ({exc.strerror or exc})") from None
    from ..runner import lock_folder

    lock = lock_folder(folder, "sweep")  # a second sweep into this folder is refused in one line
    try:
        return _run_sweep_locked(sweep, folder, serial, workers, threads, scheduler, scheduler_file, rerun,
                                 on_update, on_start, t0)
    finally:
        os.close(lock)


def _run_sweep_locked(sweep, folder, serial, workers, threads, scheduler, scheduler_file, rerun, on_update,
                      on_start, t0) -> SweepOutcome:
    table = Table(sweep, folder)
    reused = 0
    todo: list[int] = []
    for r in sweep.runs:
        old = None if rerun else read_row_json(folder / r.folder / "row.json")
        if old is not None and old.get("status") in DONE and old.get("key") == r.key:
            table.rows[r.index] = old
            reused += 1
        else:
            todo.append(r.index)
    cluster = client = None
    outcome = SweepOutcome(sweep, folder, table.rows, reused=reused)
    update = on_update or (lambda t: None)
    try:
        try:
            with _Interrupt() as guard:  # from here on a stop at any moment leaves sweep.csv
                _write_meta(sweep, folder)
                _write_table(table)  # before the cluster starts
                update(table)
                if not todo:
                    outcome.workers = "nothing to run: every row reused"
                    return outcome
                tasks = {i: make_task(sweep, sweep.runs[i], folder, threads) for i in todo}
                if not serial:
                    with guard.deferred():  # a cluster half started is not left behind by a signal
                        client, cluster = _open_dask(scheduler, scheduler_file, workers, threads, len(todo))
                if serial:
                    outcome.workers = "serial (this process)"
                    if on_start:
                        on_start(outcome.workers)
                    _run_serial(tasks, table, update)
                else:
                    _run_dask(sweep, tasks, table, update, outcome, client, cluster, threads, on_start)
        except _Stopped as s:
            outcome.interrupted = True
            outcome.signum = s.signum
    finally:
        for closer in (client, cluster):
            if closer is not None:
                try:
                    closer.close()
                except BaseException:  # noqa: BLE001 - closing after Ctrl-C may be interrupted too
                    pass
    if outcome.interrupted:
        for i in todo:
            if table.rows[i]["status"] in ("pending", "running"):
                r = sweep.runs[i]  # a run a worker finished as the stop came: its own row.json says so
                done = read_row_json(folder / r.folder / "row.json")
                table.rows[i] = done if done is not None and done.get("status") in DONE and \
                    done.get("key") == r.key else {**table.rows[i], "status": "interrupted",
                                                   "reason": "sweep interrupted before this run finished"}
        _write_table(table)
        update(table)
    outcome.rows = table.rows
    outcome.wall_time = _time.perf_counter() - t0
    return outcome


def _write_table(table: Table) -> None:
    """Rewrite sweep.csv (atomically: a full disk leaves the previous one); one line if it cannot."""
    try:
        table.write()
    except OSError as exc:
        raise SphrunError(f"{table.path}: cannot write the sweep table ({exc.strerror or exc}); the rows "
                          "written before are kept, and so are the runs' own row.json files") from None


class _Stopped(BaseException):
    """SIGINT or SIGTERM while the sweep waits (a BaseException: no ``except Exception``
    around a run or a result fetch can swallow it)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _Interrupt:
    """While a sweep waits on its runs: Ctrl-C and SIGTERM become :class:`_Stopped`."""

    def __enter__(self):
        self._old = {}
        self._defer = False
        self._pending = None
        try:  # SIGINT too: a sweep started with SIGINT ignored (a background job) still stops on it,
            for s in (signal.SIGINT, signal.SIGTERM):  # as a run does
                self._old[s] = signal.signal(s, self._term)
        except ValueError:  # not the main thread
            self._old.clear()
        return self

    def _term(self, signum, frame):
        if self._defer:
            self._pending = signum
            return
        raise _Stopped(signum)

    @contextmanager
    def deferred(self):
        """Within: SIGINT and SIGTERM are held until the block ends (then :class:`_Stopped`)."""
        self._defer = True
        try:
            yield
        finally:
            self._defer = False
        if self._pending is not None:
            raise _Stopped(self._pending)

    def __exit__(self, kind, exc, tb):
        for s, h in self._old.items():
            signal.signal(s, h)
        if kind is KeyboardInterrupt:
            raise _Stopped(signal.SIGINT) from None
        return False


def _run_serial(tasks: dict[int, dict], table: Table, update) -> None:
    for i, task in tasks.items():
        table.rows[i] = {**table.rows[i], "status": "running"}
        table.running = 1
        update(table)
        row = run_one(task)  # the runner turns a first Ctrl-C into status interrupted
        table.running = 0
        table.rows[i] = row
        _write_table(table)
        update(table)
        if row["status"] == "interrupted":
            raise _Stopped(signal.SIGINT)


def _open_dask(scheduler, scheduler_file, workers, threads, runs):
    """(client, cluster): an existing scheduler's client, or a new LocalCluster's (cluster None otherwise)."""
    import logging

    address = scheduler or (None if scheduler_file else os.environ.get("DASK_SCHEDULER_ADDRESS"))
    if address or scheduler_file:
        return _connect(address, scheduler_file), None
    from distributed import Client, LocalCluster

    import dask
    import multiprocessing.forkserver as forkserver

    n = min(workers or default_workers(threads), runs)
    # Worker processes ignore SIGINT: Ctrl-C reaches this process only, which cancels the runs
    # and closes the cluster (instead of every worker printing a traceback).  They are forked
    # from multiprocessing's fork server, started here with SIGINT ignored (which its children
    # keep), so that this process itself ignores SIGINT only for the few ms that start takes,
    # not for the whole cluster start.  SIGINT is also blocked for those ms: Linux keeps a
    # blocked signal pending even where it is ignored, so a Ctrl-C then reaches this process's
    # handler once the start is over, rather than being lost (the sweep ran on to its end).
    main = threading.current_thread() is threading.main_thread()  # only it may set handlers
    if main:
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    for attempt in (1, 2):  # a worker that dies as it starts (killed, out of memory) fails the
        try:                # whole start ("Nanny failed to start"): try once more, then say so
            with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                       scheduler_kwargs={"dashboard_address": ":0"},  # no dashboard, any port
                                       silence_logs=logging.ERROR)
            break
        except Exception as exc:  # noqa: BLE001 - RuntimeError, OSError, TimeoutError from distributed
            if attempt == 2:
                raise SphrunError(f"the dask LocalCluster of {n} worker(s) did not start twice "
                                  f"({exc_line(exc)}); sweep.csv keeps the rows not run as pending: "
                                  "run the sweep again, or with --serial") from None
    try:
        return Client(cluster), cluster
    except BaseException:
        cluster.close()
        raise


def _run_dask(sweep, tasks, table, update, outcome, client, cluster, threads, on_start):
    from distributed import as_completed

    outcome.workers = (f"LocalCluster, {len(cluster.workers)} worker processes x 1 thread, "
                       f"{threads} numba thread(s) per run" if cluster is not None else
                       f"dask scheduler {client.scheduler.address}, {len(client.nthreads())} worker(s), "
                       f"{threads} numba thread(s) per run")
    if on_start:
        on_start(outcome.workers)
    token = digest([sweep.name, _time.time(), os.getpid()])[:8]
    futures = {}
    for i, task in tasks.items():
        r = sweep.runs[i]
        fut = client.submit(run_one, task, key=f"sphrun-{sweep.name}-{r.slug}-rep{r.rep}-{token}", pure=False,
                            priority=r.particles)  # the largest first: better packing
        futures[fut] = i

    def slots() -> int:
        try:
            return sum(client.nthreads().values())
        except Exception:  # noqa: BLE001 - only for the progress display
            return 1

    table.running = min(slots(), len(futures))
    update(table)
    remaining = len(futures)
    try:
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker died (KilledWorker), a pickling error...
                row = {**table.rows[i], "status": "failed", "reason": exc_line(exc)}
                write_row_json(Path(tasks[i]["outdir"]), row)
            remaining -= 1
            table.running = min(slots(), remaining)
            table.rows[i] = row
            _write_table(table)
            update(table)
    except BaseException:
        try:
            client.cancel([f for f in futures if not f.done()], force=True)
        except Exception:  # noqa: BLE001 - the cluster may be going down already
            pass
        raise


def _write_meta(sweep: Sweep, folder: Path) -> None:
    meta = {"name": sweep.name, "sweep_file": str(sweep.path.resolve()), "description": sweep.spec.description,
            "keys": sweep.keys, "metric": sweep.metric, "repeat": sweep.spec.repeat,
            "max_steps": sweep.spec.max_steps, "runs": len(sweep.runs),
            "base": str((sweep.path.resolve().parent / sweep.spec.base).resolve()),
            "fixed": sweep.spec.fixed}
    try:  # atomically: a full disk leaves the previous file
        replace_text(folder / "sweep.json", json.dumps(json_safe(meta), indent=1, default=str) + "\n")
    except OSError as exc:
        raise SphrunError(f"{folder / 'sweep.json'}: cannot write the sweep's description "
                          f"({exc.strerror or exc})") from None
