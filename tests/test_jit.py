"""sphrun.engine.jit: the engine's kernels, compiled without Python wrappers."""

import textwrap

import numpy as np
import pytest

from sphrun.engine.jit import from_python, type_calls

from conftest import source_module

KERNEL = textwrap.dedent("""
    import numpy as np
    from numba import prange
    from sphrun.engine.jit import internal


    @internal(parallel=True)
    def doubled(x):
        out = np.zeros(x.shape[0])
        for i in prange(x.shape[0]):
            out[i] = 2.0 * x[i]
        return out


    @internal(parallel=True)
    def spread(x):
        out = np.ones((x.shape[0], 2))   # with numba's defaults, a parallel loop of its own
        for i in prange(x.shape[0]):
            out[i, 0] = x[i]
        return out
""")


def test_a_kernel_called_from_python_raises_and_from_python_calls_it(tmp_path):
    """A kernel has no CPython wrapper, so a call from Python raises TypeError (not
    a jump to code that is not there); from_python's compiled caller returns its
    value, from machine code that holds no CPython wrapper for it."""
    mod, _ = source_module(tmp_path, "sphrun_test_kernel", KERNEL)
    x = np.arange(5.0)
    with pytest.raises(TypeError, match="doubled is an engine kernel that only compiled code calls"):
        mod.doubled(x)
    np.testing.assert_array_equal(from_python(mod.doubled)(x), 2.0 * x)
    (cres,) = mod.doubled.overloads.values()
    names = {f.name for f in cres.library.get_defined_functions()}
    assert cres.fndesc.llvm_func_name in names
    assert cres.fndesc.llvm_cpython_wrapper_name not in names


def test_a_kernels_parallel_loops_are_its_pranges_for_every_signature(tmp_path):
    """parallel=True in a kernel means its prange loops alone: np.ones is filled in
    one thread, not made a parallel loop (numba's default, which compiles a second
    one here), for each signature compiled (numba empties a dict of options it is
    given; the options are an object, so the second compile gets the same)."""
    mod, _ = source_module(tmp_path, "sphrun_test_kernel", KERNEL)
    call = from_python(mod.spread)
    for dtype in (np.float64, np.float32):
        out = call(np.arange(3, dtype=dtype))
        np.testing.assert_array_equal(out, [[0, 1], [1, 1], [2, 1]])
    assert len(mod.spread.overloads) == 2
    for cres in mod.spread.overloads.values():
        loops = [f for f in cres.library.get_defined_functions() if "__numba_parfor_gufunc" in f.name]
        assert len(loops) == 1


WARMED = textwrap.dedent("""
    from numba import njit
    from sphrun.engine.jit import internal


    @internal()
    def scaled(x, a):
        for i in range(x.shape[0]):
            x[i] *= a


    @njit(inline="always")
    def orchestrate(x, a):
        scaled(x, a)


    @internal(cache=False)
    def warm(x, a):
        if a < 0.0:
            orchestrate(x, a)
""")


def test_typing_a_warm_function_compiles_what_it_calls_and_nothing_of_its_own(tmp_path):
    """type_calls types the warm function (its inlined helpers included) and
    compiles nothing of its own: the kernel it calls is compiled for the types it
    gives it and saved in numba's cache (the index lists that signature), and the
    warm function has no compiled form."""
    from numba import typeof

    from sphrun.engine.build import cache_holds

    mod, _ = source_module(tmp_path, "sphrun_test_warm", WARMED)
    x = np.arange(4.0)
    sig = (typeof(x), typeof(2.0))
    assert not cache_holds(mod, "scaled", sig)
    type_calls(mod.warm, sig)
    assert not mod.warm.overloads and not mod.warm.signatures
    assert mod.scaled.signatures == [sig]
    assert cache_holds(mod, "scaled", sig)
    assert not cache_holds(mod, "scaled", (typeof(x.astype(np.float32)), typeof(2.0)))
    from_python(mod.scaled)(x, 2.0)
    np.testing.assert_array_equal(x, 2.0 * np.arange(4.0))


CALLER = textwrap.dedent("""
    import numpy as np
    from numba import njit, prange
    from sphrun.engine.jit import internal


    @internal(parallel=True)
    def doubled_into(x, out):
        for i in prange(x.shape[0]):
            out[i] = 2.0 * x[i]


    @njit(cache=True)
    def outer(x):
        out = np.empty_like(x)
        doubled_into(x, out)
        return out
""")


def test_cached_code_whose_parallel_kernels_came_from_the_cache_loads_after_parallel_runtime(tmp_path):
    """A function compiled in a process that loaded the parallel kernel it calls
    from numba's cache (as evaluate is, after its warm functions) is cached
    without numba's note that loading it needs the parallel runtime: a fresh
    process that loads it first crashes (numba/numba#8578; should a numba release
    fix that, this assertion fails, and parallel_runtime can go).  After
    parallel_runtime it loads from the cache and computes its values."""
    import subprocess
    import sys

    (tmp_path / "sphrun_test_caller.py").write_text(CALLER)
    head = f"import sys; sys.path.insert(0, {str(tmp_path)!r}); import numpy as np; import sphrun_test_caller as m; "
    x = "x = np.arange(4.0); "

    def run(code):
        return subprocess.run([sys.executable, "-c", head + x + code], capture_output=True, text=True, timeout=300)

    kernel = run("from sphrun.engine.jit import from_python; from_python(m.doubled_into)(x, np.empty(4))")
    assert kernel.returncode == 0, kernel.stderr
    caller = run("assert list(m.outer(x)) == [0.0, 2.0, 4.0, 6.0]; assert m.outer.stats.cache_misses")
    assert caller.returncode == 0, caller.stderr
    bare = run("m.outer(x)")
    assert bare.returncode < 0, (bare.returncode, bare.stderr[-300:])   # killed: SIGSEGV, or SIGABRT from LLVM
    fixed = run("from sphrun.engine.jit import parallel_runtime; parallel_runtime(); "
                "assert list(m.outer(x)) == [0.0, 2.0, 4.0, 6.0]; assert m.outer.stats.cache_hits")
    assert fixed.returncode == 0, fixed.stderr
