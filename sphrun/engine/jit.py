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

:func:`parallel_runtime` starts numba's parallel runtime before cached code that
needs it is loaded, which numba does not always do itself.

:func:`type_calls` types a function without compiling it: numba compiles, and
caches, each function it calls as it types the call.  The warm functions of
the engine (sphrun.engine.driver.WARMS) are typed so, in a compile child beside
the one that compiles their caller, so that the caller finds its kernels in
the cache; compiled, each would link a copy of those kernels into a library of
its own, optimise and emit it again, and cache it for nothing (0.4-1 s each).
"""

from __future__ import annotations

import inspect

from numba import njit
from numba.core import compiler, sigutils
from numba.core.compiler_lock import global_compiler_lock
from numba.core.compiler_machinery import AnalysisPass, register_pass
from numba.core.cpu_options import ParallelOptions
from numba.core.registry import CPUDispatcher
from numba.core.typed_passes import NopythonTypeInference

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


@register_pass(mutates_CFG=False, analysis_only=True)
class _Typed(AnalysisPass):
    """The end of :class:`_TypeOnly`'s pipeline: the function is typed, and that is its result."""
    _name = "sphrun_typed"

    def __init__(self):
        AnalysisPass.__init__(self)

    def run_pass(self, state):
        state.cr = state.typemap
        return False


class _TypeOnly(compiler.CompilerBase):
    """numba's nopython pipeline up to type inference (the untyped passes, which
    inline the ``inline="always"`` functions, then typing), and no lowering."""

    def define_pipelines(self):
        pm = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
        end = next(k for k, (p, _) in enumerate(pm.passes) if p is NopythonTypeInference)
        del pm.passes[end + 1:]
        pm.add_pass(_Typed, "the function is typed")
        pm.finalize()
        return [pm]


def type_calls(dispatcher: CPUDispatcher, sig) -> None:
    """Type ``dispatcher``'s function for ``sig`` and compile nothing of its own:
    numba compiles (and, where they cache, caches) the functions it calls, for
    the argument types it gives them, as it types each call."""
    args, return_type = sigutils.normalize_signature(sig)
    c = dispatcher._compiler
    flags = compiler.Flags()
    c.targetdescr.options.parse_as_flags(flags, c.targetoptions)
    flags = c._customize_flags(flags)
    with global_compiler_lock:
        dispatcher.targetctx.refresh()
        compiler.compile_extra(c.targetdescr.typing_context, c.targetdescr.target_context, c.py_func, args=args,
                               return_type=return_type, flags=flags, locals=c.locals, pipeline_class=_TypeOnly)


def parallel_runtime() -> None:
    """Start numba's parallel runtime (its threading layer, whose scheduler
    functions the parallel loops' code calls) if it is not running yet.

    Call it before loading, from numba's cache, compiled code that calls parallel
    kernels.  numba starts the runtime as it loads a function whose cache entry
    says the function needs it, and writes that only on functions that compiled
    a parallel loop in the same process, or called one compiled there: a function
    compiled where every parallel kernel it calls was loaded from the cache
    (evaluate, after its warm functions, sphrun.engine.driver) says nothing, and
    loading it first kills the process: a segmentation fault, or "LLVM ERROR:
    Symbol not found: allocate_sched" (numba/numba#8578, open in numba 0.68)."""
    from numba.np.ufunc.parallel import _launch_threads

    _launch_threads()
