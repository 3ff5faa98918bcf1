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
taking, as it finishes one, the first entry in the order given whose
prerequisites are done (sphrun.engine.driver.ORDER and AFTER: the stepping
loop in one child while the other compiles the kernels the loop reaches last,
then the variant's kernels two at a time, then its parts), and numba writes
the cache.  A child dies with its parent (Linux: PR_SET_PDEATHSIG), and a
signal to the parent kills it.  Where a child fails,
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


def compile_in_child(module: ModuleType, source: str, entries: dict, after: dict | None = None,
                     typed: tuple = ()) -> bool:
    """Compile ``module``'s dispatchers ``entries`` (name -> argument values, or a
    numba signature) in child processes, for those arguments' numba types or that
    signature; True where the cache now holds them (compiled by the children, or by
    another process while this one waited for :func:`variant_lock`), False
    otherwise.  :data:`WORKERS` children take the entries in their order, each the
    next one it may start as it finishes the last: ``after`` maps an entry to the
    entries that must be compiled before it starts (those not among ``entries``
    do not count).  The entries named in ``typed`` are typed, not compiled
    (sphrun.engine.jit.type_calls: what they call is compiled), and left out of
    what the cache must hold."""
    from numba import typeof
    from numba.core.typing import Signature

    from sphrun.engine.build import cache_holds

    try:
        sigs = {name: args if isinstance(args, Signature) else tuple(typeof(a) for a in args)
                for name, args in entries.items()}
    except Exception:   # an argument numba cannot type
        return False
    with variant_lock(module):
        if all(cache_holds(module, name, sig) for name, sig in sigs.items() if name not in typed):
            return True   # another process compiled them while this one waited
        return _compile_in_child(module, source, sigs, after or {}, typed)


#: how a child is started: this checkout's sphrun first on its path, ahead of the folder it runs in
_CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from sphrun.precompile import main; sys.exit(main())"


def _compile_in_child(module: ModuleType, source: str, sigs: dict, after: dict, typed: tuple = ()) -> bool:
    """The children's compile of ``sigs`` (name -> numba signature, or argument
    types), unlocked (:func:`compile_in_child`).  Each child reads the modules to
    load, then one (name, signature, typed only) at a time from its stdin, and
    writes one byte to its reply pipe as it finishes each."""
    from sphrun.engine.build import needs

    try:
        jobs = [(name, pickle.dumps((name, sig, name in typed))) for name, sig in sigs.items()]
        modules = pickle.dumps(needs(module) + [(module.__name__, module.__file__, source)])
    except Exception:   # a type that does not pickle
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
        return _serve(children, jobs, after)
    except (OSError, ValueError, TypeError):   # no interpreter to start (an embedded Python), a child gone
        return False
    finally:
        for child, r in children:
            os.close(r)
            if child.poll() is None:
                child.kill()
            child.wait()


def next_job(pending: list, unfinished: set, after: dict):
    """The first of ``pending`` (names, in order) none of whose prerequisites
    (``after``: name -> names) is ``unfinished`` (pending or being compiled), or
    None while each waits for one."""
    for name in pending:
        if not unfinished.intersection(after.get(name, ())):
            return name
    return None


def _serve(children: list, jobs: list, after: dict) -> bool:
    """Hand ``jobs`` ((name, pickled job)) out to ``children``: to each idle child
    the :func:`next_job`, where there is one (else it waits for a busy child to
    finish); True once every job is done, False where a child failed."""
    import select

    blobs = dict(jobs)
    pending = [name for name, _ in jobs]
    busy = {}   # reply pipe -> (child, the name of its job)
    idle = list(children)

    def give():   # each idle child its next job, or the end of its input once none is left
        while idle and pending:
            name = next_job(pending, set(pending) | {n for _, n in busy.values()}, after)
            if name is None:
                return
            child, r = idle.pop(0)
            pending.remove(name)
            child.stdin.write(blobs[name])
            child.stdin.flush()
            busy[r] = (child, name)
        if not pending:
            for child, _ in idle:
                child.stdin.close()
            idle.clear()

    give()
    while busy:
        ready, _, _ = select.select(list(busy), [], [])
        for r in ready:
            if os.read(r, 1) != b".":   # the child died (a failed compile): the parent compiles instead
                return False
            idle.append((busy.pop(r)[0], r))
        give()
    if pending:   # jobs that wait on one another (or on themselves): never compiled
        return False
    return all(child.wait() == 0 for child, _ in children)


def _die_with_parent() -> None:
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))   # PR_SET_PDEATHSIG
    except Exception:
        pass


def main() -> int:
    """A compile child: load the modules (pickled on stdin), then compile (or
    type) each (name, signature, typed only) read after them, and write a byte
    to the pipe ``argv[2]`` as each is done; exits at the end of stdin.  With
    ``SPHRUN_COMPILE_LOG`` set, it appends a line to that file as it finishes
    each: its pid, the entry, and the times it started and finished it
    (benchmarks/compile_time.py --timeline)."""
    _die_with_parent()
    from sphrun.engine.build import load_module
    from sphrun.engine.jit import type_calls

    import time

    log = os.environ.get("SPHRUN_COMPILE_LOG")
    stdin = sys.stdin.buffer
    reply = int(sys.argv[2])
    for name, path, source in pickle.load(stdin):   # the modules it imports first (its geometry module), then itself
        mod = load_module(name, path, source)   # the parent's checked source
    while True:
        try:
            entry, sig, typed = pickle.load(stdin)
        except EOFError:
            return 0
        start = time.time()
        if typed:
            type_calls(getattr(mod, entry), sig)
        else:
            getattr(mod, entry).compile(sig)
        if log:
            with open(log, "a") as f:
                f.write(f"{os.getpid()} {entry} {start:.3f} {time.time():.3f}\n")
        os.write(reply, b".")


if __name__ == "__main__":
    sys.exit(main())
