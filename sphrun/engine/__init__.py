"""The compiled SPH engine: exactly what numba compiles, and the code that builds it.

- :mod:`~sphrun.engine.terms`: the registry of switches, terms, parameters and
  arrays, and :class:`EngineSpec`, :data:`Params`, :func:`bytes_per_particle`
  derived from it;
- :mod:`~sphrun.engine.body`: every compiled function of a step (a real module:
  imported as it is, the general build);
- :mod:`~sphrun.engine.build`: a variant's module generated from the body and
  its switches, compiled and cached on disk;
- :mod:`~sphrun.engine.pairs`, :mod:`~sphrun.engine.kernels`,
  :mod:`~sphrun.engine.eos`, :mod:`~sphrun.engine.grid`,
  :mod:`~sphrun.engine.collide`: the pair terms, kernels, equations of state,
  cell grid and wall collisions the body calls;
- :mod:`~sphrun.engine.state`, :mod:`~sphrun.engine.codes`: the named
  containers the body takes and the codes it writes;
- :mod:`~sphrun.engine.jit`: the decorator of the kernels only compiled code
  calls (no Python wrappers), and :func:`~sphrun.engine.jit.from_python` to call
  one from a test or benchmark.

The engine takes a spec, parameters, state and walls, never a scene config:
:mod:`sphrun.simulation` translates a scene into those and drives a run.
"""

from .build import cache_dir, engine_module  # noqa: F401
from .terms import EngineSpec, Params, bytes_per_particle, pack_params  # noqa: F401


def __getattr__(name):
    # the front end's driver, importable from here as before (sphrun.simulation imports this package)
    if name in ("Simulation", "StepReport", "neighbour_list_entries", "engine_inputs"):
        from .. import simulation

        return getattr(simulation, name)
    raise AttributeError(f"module 'sphrun.engine' has no attribute {name!r}")
