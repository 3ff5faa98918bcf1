"""PySPH's own wall-shock example, measured as sphrun's ``wall_shock`` validation
case measures itself, for the side-by-side.

PySPH's ``pysph.examples.gas_dynamics.wallshock`` is the same problem as two
colliding streams (rho 1, p 4e-7, u = +-1, gamma 1.4, 500 particles over
0.2 m on each side, t = 0.4): by symmetry its plane x = 0 is the wall.  PySPH
is a measurement here, not a dependency: ``pip install pysph`` in a separate
environment, then, per scheme (adke, gsph, mpm, tsph, psph, magma2):

    python -m pysph.examples.gas_dynamics.wallshock --scheme adke --timestep 1e-5 -d /tmp/ws_adke

(the example's default step is 1e-6; 1e-5 is what its MAGMA2 note suggests
and gives 40,000 steps), and read the metrics with

    python benchmarks/pysph_wall_shock.py /tmp/ws_adke [...]

(numpy and PySPH's file reader).  The metrics are sphrun's
(``sphrun.validation.wall_shock_error``) on the half x <= 0: the L1 density
error over the 0.2 m next to the wall, length-weighted, against rho* = 6 behind
the shock at x = -0.08 and 1 ahead of it; the density and thermal energy of the
particle nearest the wall against rho* = 6 and e* = 0.5.
"""

import sys

import numpy as np

RHO_STAR, E_STAR, SHOCK_SPEED, WINDOW = 6.0, 0.5, 0.2, 0.2  # strong-shock limit of p 4e-7 (exact: 5.99999)


def metrics(x, rho, e, m, t):
    half = x <= 0.0
    x, rho, e, m = x[half], rho[half], e[half], m[half]
    exact = np.where(x > -SHOCK_SPEED * t, RHO_STAR, 1.0)
    sel = x >= -WINDOW
    vol = m[sel] / rho[sel]
    k = int(np.argmax(x))
    return {"L1_density": float(np.sum(vol * np.abs(rho[sel] - exact[sel])) / vol.sum()),
            "wall_density_dip": float(1.0 - rho[k] / RHO_STAR),
            "wall_energy_excess": float(e[k] / E_STAR - 1.0),
            "min_energy": float(e.min())}


def main():
    from pysph.solver.utils import get_files, load
    for run_dir in sys.argv[1:]:
        data = load(get_files(run_dir)[-1])
        pa = data["arrays"]["fluid"]
        t = data["solver_data"]["t"]
        d = metrics(pa.x, pa.rho, pa.e, pa.m, t)
        print(f"{run_dir}: t = {t:.4f}, N = {pa.get_number_of_particles()}, "
              + ", ".join(f"{k} {v:.4g}" for k, v in d.items()))


if __name__ == "__main__":
    main()
