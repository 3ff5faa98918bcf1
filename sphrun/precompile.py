"""Compile a new engine variant in a child process, so that every run executes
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

The parent hands the child the generated module's source and that of the
generated module it imports (the geometry module of sphrun.engine.shared: the
texts it already checked, never re-read from disk) and the numba types of the
entry point's arguments; the child compiles them (numba writes the cache) and exits.  The
child dies with its parent (Linux: PR_SET_PDEATHSIG), and a signal to the parent
kills it.  Where the child fails, the parent compiles in-process as before
(:func:`compile_in_child` returns False) and the run goes on.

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


def compile_in_child(module: ModuleType, source: str, entries: dict) -> bool:
    """Compile ``module``'s dispatchers ``entries`` (name -> argument values, or a
    numba signature) in a child process, for those arguments' numba types or that
    signature; True where the cache now holds them (compiled by the child, or by
    another process while this one waited for :func:`variant_lock`), False
    otherwise."""
    from sphrun.engine.build import compiled_before

    with variant_lock(module):
        if compiled_before(module):   # another process compiled it while this one waited
            return True
        return _compile_in_child(module, source, entries)


def _compile_in_child(module: ModuleType, source: str, entries: dict) -> bool:
    """The child's compile, unlocked (:func:`compile_in_child`)."""
    from numba import typeof
    from numba.core.typing import Signature

    from sphrun.engine.build import needs

    try:
        sigs = {name: args if isinstance(args, Signature) else tuple(typeof(a) for a in args)
                for name, args in entries.items()}
        modules = needs(module) + [(module.__name__, module.__file__, source)]
        payload = pickle.dumps((modules, sigs))
    except Exception:   # an argument numba cannot type, or a type that does not pickle
        return False
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    try:
        done = subprocess.run([sys.executable, "-m", "sphrun.precompile"], input=payload, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    except (OSError, ValueError, TypeError):   # no interpreter to start (an embedded Python)
        return False
    return done.returncode == 0


def _die_with_parent() -> None:
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))   # PR_SET_PDEATHSIG
    except Exception:
        pass


def main() -> int:
    _die_with_parent()
    modules, sigs = pickle.loads(sys.stdin.buffer.read())
    from sphrun.engine.build import load_module

    for name, path, source in modules:   # the modules it imports first (its geometry module), then itself
        mod = load_module(name, path, source)   # the parent's checked source
    for entry, sig in sigs.items():
        getattr(mod, entry).compile(sig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
