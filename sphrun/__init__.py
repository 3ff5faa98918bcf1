"""sphrun: a batch experiment runner for smoothed particle hydrodynamics.

Library API (the CLI is a thin layer over it)::

    from sphrun import load_config, run, load
    cfg = load_config("configs/funnel.yaml")
    result = run(cfg, "results/funnel")
    traj = load("results/funnel/trajectory.h5")
"""

__version__ = "0.1.0"

import importlib as _importlib

#: the library API, each name imported from its module on first use (PEP 562), so that
#: ``import sphrun`` (and the CLI's start, where Ctrl-C must still be a clean exit) stays light
_API = {"SceneConfig": "config", "load_config": "config", "parse_config": "config", "ConfigError": "errors",
        "SphrunError": "errors", "Trajectory": "io", "load": "io", "RunResult": "runner", "run": "runner"}

__all__ = ["SceneConfig", "load_config", "parse_config", "run", "load", "RunResult", "Trajectory",
           "ConfigError", "SphrunError", "__version__"]


def __getattr__(name: str):
    if name in _API:
        value = getattr(_importlib.import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    try:  # a submodule (sphrun.layout, ...) not imported yet
        return _importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError:
        raise AttributeError(f"module 'sphrun' has no attribute {name!r}") from None


def __dir__():
    return sorted(set(globals()) | set(_API))
