"""The reference curve of sphrun's ``kelvin_helmholtz`` validation case: the
Kelvin-Helmholtz set-up of McNally, Lyra & Passy (2012) run by a grid code,
pyro2's fourth-order finite-volume compressible solver (``compressible_fv4``,
Zingale et al.), and its mode amplitude over time.

pyro2 is a measurement here, not a dependency: ``pip install pyro-hydro`` in a
separate environment, then

    python benchmarks/kelvin_helmholtz_reference.py 64 128 256 > kh_reference.csv

runs the problem on each grid (the run at 256^2 takes about an hour on two
cores) and prints ``time,nx64,nx128,...``: the amplitude every 0.05 in time.
pyro2's own ``kh`` problem is McNally et al.'s smooth set-up; it is run with
their values (u_1 = +0.5 in the light fluid, gamma 5/3, pressure 2.5).  The
amplitude is the one sphrun measures (``sphrun.validation.kh_mode_amplitude``):
McNally et al. eq. 10-13 with each cell weighted by its area, here evaluated
after every step and interpolated to the output times.
"""

import sys

import numpy as np

TIMES = np.round(np.arange(0.0, 2.0 + 1e-9, 0.05), 10)


def mode_amplitude(x, y, vy, vol):
    """McNally et al. (2012) eq. 10-13, each element weighted by its volume
    (the same formula as ``sphrun.validation.kh_mode_amplitude``)."""
    yy = np.where(y < 0.5, y, 1.0 - y)
    w = vol * np.exp(-4.0 * np.pi * np.abs(yy - 0.25))
    s = np.sum(vy * w * np.sin(4.0 * np.pi * x))
    c = np.sum(vy * w * np.cos(4.0 * np.pi * x))
    return float(2.0 * np.hypot(s, c) / np.sum(w))


def run(nx: int) -> np.ndarray:
    from pyro import Pyro

    p = Pyro("compressible_fv4")
    p.initialize_problem("kh", inputs_dict={
        "mesh.nx": nx, "mesh.ny": nx, "eos.gamma": 5.0 / 3.0, "kh.u_1": 0.5, "kh.u_2": -0.5,
        "kh.rho_1": 1.0, "kh.rho_2": 2.0, "driver.tmax": float(TIMES[-1]), "driver.max_steps": 10 ** 7})
    sim = p.sim

    def amplitude():
        d = sim.cc_data
        g = d.grid
        rho = d.get_var("density").v()
        vy = d.get_var("y-momentum").v() / rho
        x = g.x2d[g.ilo:g.ihi + 1, g.jlo:g.jhi + 1]
        y = g.y2d[g.ilo:g.ihi + 1, g.jlo:g.jhi + 1]
        return mode_amplitude(x.ravel(), y.ravel(), vy.ravel(), np.full(x.size, g.dx * g.dy))

    ts, ms = [0.0], [amplitude()]
    while not sim.finished():
        p.single_step()
        ts.append(sim.cc_data.t)
        ms.append(amplitude())
    return np.interp(TIMES, ts, ms)


def main():
    grids = [int(a) for a in sys.argv[1:]] or [64, 128]
    cols = [run(nx) for nx in grids]
    print("time," + ",".join(f"nx{nx}" for nx in grids))
    for k, t in enumerate(TIMES):
        print(f"{t:.2f}," + ",".join(f"{c[k]:.6f}" for c in cols))


if __name__ == "__main__":
    main()
