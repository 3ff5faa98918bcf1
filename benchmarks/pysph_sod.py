"""PySPH's own Sod shock tube with equal-mass particles, measured as sphrun's
``sod_equal_mass`` validation case measures itself, for the side-by-side.

PySPH's ``pysph.examples.gas_dynamics.sod_shocktube`` is the equal-mass set-up
by default (``--dscheme constant_mass``: right-hand spacing 8 times the left,
mirror walls at +-0.5).  PySPH is a measurement here, not a dependency:
``pip install pysph`` in a separate environment, then, per scheme (psph, tsph,
magma2, mpm, adke, gsph):

    python -m pysph.examples.gas_dynamics.sod_shocktube --scheme psph --nl 400 --tf 0.2 -d /tmp/sod_psph

(400 particles in the left half metre, t = 0.2, the example's fixed step 1e-4),
and read the metrics with

    python benchmarks/pysph_sod.py /tmp/sod_psph [...]

(numpy and PySPH's file reader).  The metrics are sphrun's
(``sphrun.validation.sod_error``): the L1 density error over x in [-0.4, 0.4]
against the exact Riemann solution, each particle weighted by its volume
(m / rho; a scheme that does not save m has equal masses here, so 1 / rho),
and the contact blip, the largest |p - p*| / p* within 0.05 of the contact.
The exact solution is sphrun's own (``sphrun/riemann.py``, loaded by path, so
this script needs nothing of sphrun installed).
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np

GAMMA = 1.4
_spec = importlib.util.spec_from_file_location(
    "sphrun_riemann", Path(__file__).resolve().parent.parent / "sphrun" / "riemann.py")
riemann = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = riemann  # (its dataclasses look their module up)
_spec.loader.exec_module(riemann)


def metrics(x, rho, p, vol, t):
    left, right = riemann.State(1.0, 0.0, 1.0), riemann.State(0.125, 0.0, 0.1)
    star = riemann.star_state(left, right, GAMMA)
    re, _, _ = riemann.sample(left, right, GAMMA, x, t, 0.0)
    sel = (x >= -0.4) & (x <= 0.4)
    w = vol[sel] / vol[sel].sum()
    near = sel & (np.abs(x - star.u * t) < 0.05)
    return {"L1_density": float(np.sum(w * np.abs(rho - re)[sel])),
            "contact_blip": float(np.max(np.abs(p[near] - star.p)) / star.p)}


def main():
    from pysph.solver.utils import get_files, load
    for run_dir in sys.argv[1:]:
        data = load(get_files(run_dir)[-1])
        pa = data["arrays"]["fluid"]
        t = data["solver_data"]["t"]
        vol = pa.m / pa.rho if "m" in pa.output_property_arrays else 1.0 / pa.rho
        d = metrics(pa.x, pa.rho, pa.p, vol, t)
        print(f"{run_dir}: t = {t:.4f}, N = {pa.get_number_of_particles()}, "
              + ", ".join(f"{k} {v:.4g}" for k, v in d.items()))


if __name__ == "__main__":
    main()
