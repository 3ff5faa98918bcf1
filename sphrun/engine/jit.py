"""The decorator of the engine's kernels: functions that only compiled code calls.

numba compiles two wrappers beside every function it compiles: a CPython
wrapper, which unboxes each argument from its Python object (one block of code
per array, per field of a named tuple of arrays), and a C wrapper for function
pointers.  The engine's kernels take up to 27 arrays and are called by
``advance``, ``evaluate`` and the other parts alone, so those wrappers are
compiled, optimised, emitted and cached for nothing.  :func:`internal` compiles
a kernel without them.

It also keeps numba's automatic parallelisation to the ``prange`` loops the
code spells out: numba would otherwise make a parallel loop of each
``np.zeros``/``np.ones`` (one more parallel region a call, each compiled as a
kernel of its own) and try to fuse loops, which the kernels do by hand where it
pays.  Results do not change: an array filled in one thread holds the same values.
Both together take about a fifth off a new geometry's compile (the funnel from
an empty cache, benchmarks/compile_time.py: 25.6 s before, 20.4 s after).

A kernel called from Python would jump to a wrapper that is not there, so
calling one raises ``TypeError``; tests and benchmarks that time or check one
kernel call it through :func:`from_python`, a compiled function that calls it.
"""

from __future__ import annotations

import inspect

from numba import njit
from numba.core.cpu_options import ParallelOptions
from numba.core.registry import CPUDispatcher

#: numba's parallel options with every automatic transformation off but the prange
#: loops (an object: numba copies it for each compile, where it empties a dict)
PRANGE_ONLY = ParallelOptions({"prange": True, "comprehension": False, "reduction": False, "inplace_binop": False,
                               "setitem": False, "numpy": False, "stencil": False, "fusion": False})


class InternalDispatcher(CPUDispatcher):
    """A dispatcher whose compiled forms have no CPython wrapper: compiled code
    calls them, Python does not (:func:`from_python`)."""

    def __call__(self, *args, **kwargs):
        raise TypeError(f"{self.py_func.__qualname__} is an engine kernel that only compiled code calls; "
                        "call it from Python through sphrun.engine.jit.from_python")


def internal(**options):
    """``@njit(cache=True, **options)`` for a kernel that only compiled code calls:
    without the CPython and C wrappers, and with ``parallel=True`` meaning its
    prange loops alone (module docstring)."""
    cache = options.pop("cache", True)
    options.update(no_cpython_wrapper=True, no_cfunc_wrapper=True)
    if options.get("parallel") is True:
        options["parallel"] = PRANGE_ONLY

    def decorate(fn):
        disp = InternalDispatcher(py_func=fn, locals={}, targetoptions=dict(options))
        if cache:
            disp.enable_caching()
        return disp

    return decorate


def from_python(kernel: CPUDispatcher):
    """A compiled function that calls ``kernel`` with the same arguments and returns
    what it returns, for Python callers (tests, benchmarks).  It is compiled in
    this process, not cached; the kernel itself loads from numba's cache."""
    names = list(inspect.signature(kernel.py_func).parameters)
    args = ", ".join(names)
    scope = {"kernel": kernel}
    exec(f"def call({args}):\n    return kernel({args})\n", scope)
    return njit(scope["call"])
