"""The thread count on a shared machine (sphrun.threads): a run uses the cores
other work leaves free, measured with real CPU-bound processes, and never more
than numba's count or fewer than one."""

import subprocess
import sys
import time

import numba
import pytest

import sphrun
from sphrun.threads import ThreadGovernor, threads_for

from conftest import cfg_of, scene

SPIN = "import time\nt = time.time() + 60\nwhile time.time() < t:\n    pass\n"


@pytest.fixture
def two_threads():
    """numba at two threads for the test (an earlier test in the process may have
    left it at one: a serial sweep sets its worker's count), given back after."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs NUMBA_NUM_THREADS >= 2")
    old = numba.get_num_threads()
    numba.set_num_threads(2)
    yield 2
    numba.set_num_threads(old)


@pytest.mark.parametrize("others, cores, cap, expected", [
    (0.0, 2, 2, 2), (0.3, 2, 2, 2), (0.6, 2, 2, 1), (1.0, 2, 2, 1), (2.0, 2, 2, 1), (5.0, 2, 2, 1),
    (0.0, 8, 4, 4), (3.0, 8, 8, 5), (0.0, 1, 1, 1),
])
def test_threads_for_counts_the_free_cores(others, cores, cap, expected):
    assert threads_for(others, cores, cap) == expected


@pytest.mark.quiet
def test_busy_processes_lower_the_count_and_it_is_given_back(two_threads):
    """Two CPU-bound processes on the cores: the governor measures about two busy
    cores of others (its own CPU time left out) and goes down to one thread;
    restore() gives numba back the count it started with."""
    cap = numba.get_num_threads()
    busy = max(2, ThreadGovernor().cores)
    procs = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(busy)]
    try:
        time.sleep(0.5)
        gov = ThreadGovernor(interval=0.0)
        time.sleep(1.5)
        assert gov.update(force=True) == 1
        assert gov.others > gov.cores - 0.6
        assert numba.get_num_threads() == 1
        gov.restore()
        assert numba.get_num_threads() == cap
    finally:
        for p in procs:
            p.kill()
            p.wait()


@pytest.mark.quiet
def test_work_of_its_own_children_is_not_other_work(two_threads):
    """A child the run waits for (the engine compiled in a child process) spins a
    core for the whole look: that is the run's own work, so the governor sees no
    other load and keeps both threads (before, it measured a busy core and fell
    to one thread, and the summary blamed other work)."""
    gov = ThreadGovernor(interval=0.0)
    subprocess.run([sys.executable, "-c", SPIN.replace("60", "1.5")], check=True)
    assert gov.update(force=True) == 2
    assert gov.others < 0.5
    assert gov.lowest == 2


def test_a_scene_that_sets_its_threads_keeps_them(tmp_path, two_threads):
    """run.threads fixes the count: no adaptation, and the summary says so; the
    frames are those of a run with the other count (results do not depend on it)."""
    base = scene(2, time__end=0.02, output__frames=2)
    cap = numba.get_num_threads()
    one = sphrun.run(cfg_of({**base, "run": {"threads": 1}}), tmp_path / "one")
    assert numba.get_num_threads() == cap   # given back after the run
    free = sphrun.run(cfg_of(base), tmp_path / "free")
    assert one.threads["adaptive"] is False and one.threads["cap"] == one.threads["lowest"] == 1
    assert free.threads["cap"] == cap == 2
    a, b = sphrun.load(one.outdir), sphrun.load(free.outdir)
    assert (a.position[-1] == b.position[-1]).all() and (a.density[-1] == b.density[-1]).all()
