"""Observable columns, counters, status and dt-limit codes of the engine
(defined in :mod:`sphrun.engine.codes`), under the name the front end uses."""

from .engine.codes import *  # noqa: F401,F403
from .engine.codes import CHECK_KEYS, LIMIT_NAMES, OBS_COLUMNS, OBS_NAMES, STATUS_NAMES  # noqa: F401
