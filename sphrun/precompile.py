"""Compile a new engine variant in child processes, so that every run executes
the machine code numba's cache holds.

Why: a variant compiled in the running process does not compute what a later
process that loads it from the cache computes.  A run that compiled its engine
and the same run resumed, which loads the engine from the cache, parted in the
last bits from the first step (Taylor-Green: accelerations 1.7e-13 apart after
the first evaluation, with equal inputs, densities and pressures), and loading
the module again from the cache inside the compiling process did not change
its result.  The likely reading (not proven): numba compiles each engine
function into its own library and links the callees' code into each caller;
in the compiling process the JIT binds a caller's calls to the callee
definitions it already holds (compiled on their own), while the cache stores
the caller with its own linked-in copies, optimised together with it.  Compiled in a child
and loaded from the cache here, the first run of a variant and every later run
execute the same code, and resume is bit for bit for it too.

The parent hands the children the generated module's source and that of the
generated modules it imports (the geometry module of sphrun.engine.shared: the
texts it already checked, never re-read from disk), then the entry points'
numba signatures one at a time: :data:`WORKERS` children compile at once, each
taking the next entry as it finishes one, in the order given
(sphrun.engine.driver.ORDER: the stepping loop in one child while the other
compiles the kernels the loop reaches last, then the variant's parts), and
numba writes the cache.  A child dies with its parent (Linux:
PR_SET_PDEATHSIG), and a signal to the parent kills it.  Where a child fails,
the parent compiles in-process as before (:func:`compile_in_child` returns
False) and the run goes on.

One variant is compiled once, however many processes ask for it at the same
time (the workers of a sweep, the runs of a batch, a test suite on several
cores): the compile holds an exclusive lock on a file beside the generated
module (``<module>.lock``, :func:`variant_lock`), and a process that waited
for the lock finds the cache filled and loads it instead of compiling again.
The lock is the kernel's (``flock``): a process that dies holding it, or is
killed, lets it go.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import subprocess
import sys
from pathlib import Path
from types import ModuleType


@contextlib.contextmanager
def variant_lock(module: ModuleType):
    """Hold the exclusive lock of ``module``'s compile (``<module>.lock`` beside its
    file, in the private engine cache) for the block; waits while another process
    holds it.  Where the lock file cannot be made (a read-only folder), the block
    runs unlocked: a duplicate compile, never a wrong one."""
    import fcntl

    path = Path(module.__file__).with_suffix(".lock")
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o600)
    except OSError:
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)   # closing the descriptor releases the lock


#: processes that compile at once: the two cores of the machines sphrun is measured on
#: (the order of a compile, sphrun.engine.driver.ORDER, keeps no more than two busy)
WORKERS = 2


def compile_in_child(module: ModuleType, source: str, entries: dict) -> bool:
    """Compile ``module``'s dispatchers ``entries`` (name -> argument values, or a
    numba signature) in child processes, for those arguments' numba types or that
    signature; True where the cache now holds them (compiled by the children, or by
    another process while this one waited for :func:`variant_lock`), False
    otherwise.  :data:`WORKERS` children take the entries in their order, each the
    next one as it finishes the last."""
    from sphrun.engine.build import compiled_before

    with variant_lock(module):
        if compiled_before(module, entries):   # another process compiled it while this one waited
            return True
        return _compile_in_child(module, source, entries)


#: how a child is started: this checkout's sphrun first on its path, ahead of the folder it runs in
_CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from sphrun.precompile import main; sys.exit(main())"


def _compile_in_child(module: ModuleType, source: str, entries: dict) -> bool:
    """The children's compile, unlocked (:func:`compile_in_child`).  Each child reads
    the modules to load, then one (name, signature) at a time from its stdin, and
    writes one byte to its reply pipe as it finishes each."""
    from numba import typeof
    from numba.core.typing import Signature

    from sphrun.engine.build import needs

    try:
        jobs = [(name, args if isinstance(args, Signature) else tuple(typeof(a) for a in args))
                for name, args in entries.items()]
        modules = pickle.dumps(needs(module) + [(module.__name__, module.__file__, source)])
        jobs = [pickle.dumps(job) for job in jobs]
    except Exception:   # an argument numba cannot type, or a type that does not pickle
        return False
    root = str(Path(__file__).resolve().parent.parent)
    children = []   # (process, its reply pipe's read end)
    try:
        for _ in range(min(WORKERS, len(jobs))):
            r, w = os.pipe()
            try:
                child = subprocess.Popen([sys.executable, "-c", _CHILD, root, str(w)], stdin=subprocess.PIPE,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, pass_fds=(w,))
            except BaseException:
                os.close(r)
                raise
            finally:
                os.close(w)
            children.append((child, r))
        for child, _ in children:
            child.stdin.write(modules)
        return _serve(children, jobs)
    except (OSError, ValueError, TypeError):   # no interpreter to start (an embedded Python), a child gone
        return False
    finally:
        for child, r in children:
            os.close(r)
            if child.poll() is None:
                child.kill()
            child.wait()


def _serve(children: list, jobs: list) -> bool:
    """Hand ``jobs`` (pickled) out to ``children`` in order, the next to whichever
    finishes first; True once every job is done, False where a child failed."""
    import select

    jobs = list(jobs)
    busy = {}

    def give(child, r):   # the next job, or the end of its input
        if jobs:
            child.stdin.write(jobs.pop(0))
            child.stdin.flush()
            busy[r] = child
        else:
            child.stdin.close()

    for child, r in children:
        give(child, r)
    while busy:
        ready, _, _ = select.select(list(busy), [], [])
        for r in ready:
            if os.read(r, 1) != b".":   # the child died (a failed compile): the parent compiles instead
                return False
            give(busy.pop(r), r)
    return all(child.wait() == 0 for child, _ in children)


def _die_with_parent() -> None:
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))   # PR_SET_PDEATHSIG
    except Exception:
        pass


def main() -> int:
    """A compile child: load the modules (pickled on stdin), then compile each
    (name, signature) read after them, and write a byte to the pipe ``argv[2]``
    as each is done; exits at the end of stdin."""
    _die_with_parent()
    from sphrun.engine.build import load_module

    stdin = sys.stdin.buffer
    reply = int(sys.argv[2])
    for name, path, source in pickle.load(stdin):   # the modules it imports first (its geometry module), then itself
        mod = load_module(name, path, source)   # the parent's checked source
    while True:
        try:
            entry, sig = pickle.load(stdin)
        except EOFError:
            return 0
        getattr(mod, entry).compile(sig)
        os.write(reply, b".")


if __name__ == "__main__":
    sys.exit(main())
