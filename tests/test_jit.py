"""sphrun.engine.jit: the engine's kernels, compiled without Python wrappers."""

import textwrap

import numpy as np
import pytest

from sphrun.engine.jit import from_python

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
