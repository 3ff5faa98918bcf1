"""The observed order of convergence: a least-squares line in log-log.

Validation studies (:func:`sphrun.validation.convergence`) and sweep reports
(:mod:`sphrun.sweep_report`) both fit error ~ C resolution^p by the one
function here, :func:`convergence_order`.
"""

from __future__ import annotations

import numpy as np


def convergence_order(resolution, error) -> tuple[float, float]:
    """(slope, intercept) of the least-squares line log(error) = slope log(resolution) + intercept.

    Pairs where either value is not finite or not positive are left out; fewer
    than two distinct resolutions left is a ValueError."""
    x = np.asarray(resolution, float)
    y = np.asarray(error, float)
    good = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if len(np.unique(x[good])) < 2:
        raise ValueError("need errors at two or more resolutions")
    slope, intercept = np.polyfit(np.log(x[good]), np.log(y[good]), 1)
    return float(slope), float(intercept)
