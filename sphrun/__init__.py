"""sphrun: a batch experiment runner for smoothed particle hydrodynamics.

Library API (the CLI is a thin layer over it)::

    from sphrun import load_config, run, load
    cfg = load_config("configs/funnel.yaml")
    result = run(cfg, "results/funnel")
    traj = load("results/funnel/trajectory.h5")
"""

__version__ = "0.1.0"

from .config import SceneConfig, load_config, parse_config  # noqa: E402
from .errors import ConfigError, SphrunError  # noqa: E402
from .io import Trajectory, load  # noqa: E402
from .runner import RunResult, run  # noqa: E402

__all__ = ["SceneConfig", "load_config", "parse_config", "run", "load", "RunResult", "Trajectory",
           "ConfigError", "SphrunError", "__version__"]
