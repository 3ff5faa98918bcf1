"""How many threads a run uses on a machine other work shares.

The engine's parallel loops meet at a barrier several times a step, and the
OpenMP threads that wait there spin.  When other processes hold cores, a
spinning thread that loses its core stalls the whole step: measured with
two other CPU-bound processes on a 2-core machine (``sphrun bench --busy 2``),
two threads ran 4-50 times slower than one.  So where ``run.threads`` is not
set, a run uses only the cores the other work leaves free, re-measured every
``interval`` seconds while it runs: the CPU time the whole machine spent
(``/proc/stat``) minus this process's own and its finished children's
(``os.times``), over the wall time between two looks.  Results do not depend
on the thread count (each sum is taken in one fixed order), so this changes
the speed only.

Off Linux (no ``/proc/stat``) the thread count stays as numba has it.
"""

from __future__ import annotations

import os
import time
from typing import Optional

#: seconds between two looks at the machine's load while a run goes on
INTERVAL = 2.0
#: the fraction of a core others must leave free for this process to use it
FREE_FRACTION = 0.5


def _machine_busy() -> Optional[float]:
    """CPU seconds the whole machine has spent busy since boot (None off Linux)."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu":
        return None
    ticks = [int(v) for v in fields[1:]]
    idle = ticks[3] + (ticks[4] if len(ticks) > 4 else 0)   # idle + iowait
    busy = sum(ticks[:8]) - idle                              # user .. steal, without guest (in user)
    return busy / os.sysconf("SC_CLK_TCK")


def _own() -> float:
    """CPU seconds this process (all its threads) and the children it has waited
    for have used: a run's own work includes the engine compiled in a child
    (sphrun.precompile), which is not other work taking the cores."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def threads_for(others: float, cores: int, cap: int) -> int:
    """Threads to use where other work keeps ``others`` cores busy: the cores it
    leaves free (a core counts where at least FREE_FRACTION of it is), at least
    one and at most ``cap``."""
    return max(1, min(cap, int(cores - others + FREE_FRACTION)))


class ThreadGovernor:
    """Sets numba's thread count for a run from the load of other work.

    ``fixed``: the count the scene asked for (``run.threads``, at most
    ``NUMBA_NUM_THREADS``): set here and never changed.  Otherwise the cap is
    numba's count at the start (``NUMBA_NUM_THREADS``, or what a sweep gave its
    worker), and :meth:`update` lowers or restores it.  :meth:`restore` gives
    numba back the count it had before.
    """

    def __init__(self, fixed: Optional[int] = None, interval: float = INTERVAL):
        import numba

        self._numba = numba
        self._before = numba.get_num_threads()
        if fixed is not None:
            numba.set_num_threads(min(fixed, numba.config.NUMBA_NUM_THREADS))
        self.cap = numba.get_num_threads()
        self.cores = cores()
        self.interval = interval
        self.adaptive = fixed is None and _machine_busy() is not None
        self.current = self.cap
        self.lowest = self.cap
        self.changes = 0
        self.others = 0.0
        self._last = self._look()

    def _look(self):
        return time.perf_counter(), _machine_busy(), _own()

    def update(self, force: bool = False) -> int:
        """Look at the machine again if ``interval`` has passed (or ``force``) and
        set the thread count; returns the count in use."""
        if not self.adaptive:
            return self.current
        now = time.perf_counter()
        if not force and now - self._last[0] < self.interval:
            return self.current
        wall, busy, own = self._look()
        dt = wall - self._last[0]
        if busy is None or dt <= 0.05:
            return self.current
        self.others = max(0.0, ((busy - self._last[1]) - (own - self._last[2])) / dt)
        self._last = (wall, busy, own)
        n = threads_for(self.others, self.cores, self.cap)
        if n != self.current:
            self._numba.set_num_threads(n)
            self.current = n
            self.changes += 1
            self.lowest = min(self.lowest, n)
        return n

    def restore(self) -> None:
        """Give numba back the count it had before this governor."""
        if self._numba.get_num_threads() != self._before:
            self._numba.set_num_threads(self._before)
        self.current = self._before

    def summary(self) -> dict:
        return {"cap": self.cap, "lowest": self.lowest, "changes": self.changes, "adaptive": self.adaptive,
                "other_load": round(self.others, 2)}
