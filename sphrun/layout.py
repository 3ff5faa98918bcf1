"""Observable columns, counters, status and dt-limit codes of the engine
(defined in :mod:`sphrun.engine.codes`), under the name the front end uses."""

from .engine.codes import *  # noqa: F401,F403
