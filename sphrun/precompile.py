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

The parent hands the child the generated module's source (the text it already
checked, never re-read from disk) and the numba types of the entry point's
arguments; the child compiles them (numba writes the cache) and exits.  The
child dies with its parent (Linux: PR_SET_PDEATHSIG), and a signal to the parent
kills it.  Where the child fails, the parent compiles in-process as before
(:func:`compile_in_child` returns False) and the run goes on.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path
from types import ModuleType


def compile_in_child(module: ModuleType, source: str, entries: dict[str, tuple]) -> bool:
    """Compile ``module``'s dispatchers ``entries`` (name -> argument values) in a
    child process for those arguments' numba types; True where the child
    compiled them all (the cache now holds them), False otherwise."""
    from numba import typeof

    try:
        sigs = {name: tuple(typeof(a) for a in args) for name, args in entries.items()}
        payload = pickle.dumps((module.__name__, module.__file__, source, sigs))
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
    name, path, source, sigs = pickle.loads(sys.stdin.buffer.read())
    from sphrun.engine.build import load_module

    mod = load_module(name, path, source)   # the parent's checked source
    for entry, sig in sigs.items():
        getattr(mod, entry).compile(sig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
