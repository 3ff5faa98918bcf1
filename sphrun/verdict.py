"""The stability verdict: when a run counts as stable.

One set of rules judges every run, wherever a verdict is shown: the run
report and its index (``sphrun report``, :mod:`sphrun.report`) and the
stability map (``sphrun stability``, :mod:`sphrun.stability`).  The energy
drift they judge is the one of the run summary (:func:`energy_drift`, used by
:mod:`sphrun.runner` for ``summary.json``).

A run is *stable* when every check holds (:data:`RULES`, in this order):

=========  =====================================================================
completed  the run's status is ``completed``
finite     every frame is free of NaN/inf
cfl        the max CFL number u_max dt/dx is at most its bound (``checks.cfl_max``)
energy     the total energy grew by at most :data:`ENERGY_GROWTH_MAX` (1 %) of its
           scale, (E_end - E_0) / scale with scale = max(|E_0|, max kinetic
           energy): dissipation is allowed, spurious growth is not
density    max |rho - rho0|/rho0 is at most :data:`DENSITY_DEV_MAX` (20 %), for a
           stiff gas (Tait) only: an ideal gas may compress freely
escaped    no particle is outside the container at the end
=========  =====================================================================

A check whose fact is not known is left out: the stability map judges each
point from its run summary alone, which does not say whether the frames are
finite or where the particles are, so its verdict rests on completed, cfl,
energy and density.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .config import SceneConfig, Tait

ENERGY_GROWTH_MAX = 0.01
DENSITY_DEV_MAX = 0.20


@dataclass(frozen=True)
class Rule:
    """One check of the verdict."""

    key: str        # the check's name
    text: str       # the rule, as the reports list it
    failure: str    # what a broken rule is called: "NOT stable: ..." and a stability map's reason


RULES = (
    Rule("completed", "run status is completed", "not completed"),
    Rule("finite", "every frame is free of NaN/inf", "NaN/inf in a frame"),
    Rule("cfl", "max CFL number <= its bound", "CFL above its bound"),
    Rule("energy", f"energy growth (E_end - E_0)/scale <= {ENERGY_GROWTH_MAX:g}", "energy grew"),
    Rule("density", f"max |rho - rho0|/rho0 <= {DENSITY_DEV_MAX:.2f} (stiff gas only: an ideal gas may "
                    "compress freely)", f"density deviation > {DENSITY_DEV_MAX * 100:g} %"),
    Rule("escaped", "no particle outside the container at the end", "particles escaped"),
)
#: check name -> the rule, in the order reports list them
VERDICT_RULES = {r.key: r.text for r in RULES}
_FAILURE = {r.key: r.failure for r in RULES}


def energy_drift(ekin: np.ndarray, etherm: np.ndarray, epot: np.ndarray,
                 ekin_max: Optional[float] = None) -> tuple[float, float]:
    """(relative drift, change [J]) of the total energy between the first and last entries.

    The drift is relative to the larger of |E_0| and the largest kinetic energy
    seen (``ekin_max``, else the largest entry of ``ekin``), so a scene starting
    at rest with E_0 ~ 0 still gets a meaningful scale (the engine's
    energy-growth check uses the same scale)."""
    e = ekin + etherm + epot
    scale = max(abs(float(e[0])), float(np.max(ekin)) if ekin_max is None else ekin_max, 1e-300)
    return float(e[-1] - e[0]) / scale, float(e[-1] - e[0])


def checks(cfg: SceneConfig, *, status: str, max_cfl: float, energy_drift: float, max_density_deviation: float,
           finite: Optional[bool] = None, escaped: Optional[int] = None) -> dict[str, bool]:
    """Each check of :data:`RULES` -> whether it holds, for a run of scene ``cfg``.

    ``finite`` (every frame free of NaN/inf) and ``escaped`` (particles outside
    the container at the end) may be None when they are not known: their
    checks are then left out."""
    out = {
        "completed": status == "completed",
        "finite": finite,
        "cfl": max_cfl <= cfg.checks.cfl_max,
        "energy": energy_drift <= ENERGY_GROWTH_MAX,
        "density": max_density_deviation <= DENSITY_DEV_MAX or not isinstance(cfg.material.eos, Tait),
        "escaped": None if escaped is None else escaped == 0,
    }
    return {k: bool(v) for k, v in out.items() if v is not None}


def is_stable(result: dict[str, bool]) -> bool:
    """Every check holds."""
    return all(result.values())


def verdict(result: dict[str, bool]) -> str:
    """``stable``, or ``NOT stable: `` and what failed, in words (``not completed, CFL above its bound``)."""
    if is_stable(result):
        return "stable"
    return "NOT stable: " + ", ".join(failures(result))


def failures(result: dict[str, bool]) -> list[str]:
    """What each failed check is called in words (``CFL above its bound``, ``energy grew``, ...)."""
    return [_FAILURE[k] for k, ok in result.items() if not ok]
