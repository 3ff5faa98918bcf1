"""The Kelvin-Helmholtz instability of McNally, Lyra & Passy (2012) in PySPH,
for the side-by-side with sphrun's ``kelvin_helmholtz`` validation case (same
lattice, same initial state, same metric).

The set-up is PySPH's own ``pysph.examples.gas_dynamics.kelvin_helmholtz_instability``
(McNally et al.'s smooth shear layers: rho 1 / 2, u +-0.5, a layer width 0.025,
p 2.5, gamma 5/3, v_y = 0.01 sin(4 pi x), a periodic unit box, particles on a
square lattice with masses rho dx^2) with the lattice size as an option, and
each scheme with the settings of that example.  PySPH is a measurement here,
not a dependency: ``pip install pysph`` in a separate environment, then

    python benchmarks/pysph_kelvin_helmholtz.py --scheme mpm --nx 64 -d /tmp/pysph_kh_mpm

and read the mode amplitude over time with

    python benchmarks/pysph_kelvin_helmholtz.py --measure DIR [...]

(this part needs numpy and PySPH's file reader).  The metric is sphrun's
(``sphrun.validation.kh_mode_amplitude``): McNally et al.'s eq. 10-13, the
amplitude of the sin/cos(4 pi x) mode of v_y weighted by exp(-4 pi |y - 1/4|)
(its mirror about y = 1/2 in the upper half), each particle weighted by its
volume m / rho; the reference curve is a grid code's
(``benchmarks/kelvin_helmholtz_reference.py``).
"""

import sys
from pathlib import Path

import numpy as np

from kelvin_helmholtz_reference import mode_amplitude  # beside this file

GAMMA = 5.0 / 3.0
REFERENCE = (Path(__file__).resolve().parent.parent / "sphrun" / "reference"
             / "kelvin_helmholtz_mcnally2012" / "pyro2_fv4_mode_amplitude.csv")
RHO1, RHO2, U1, U2, LAYER, P0, DVY = 1.0, 2.0, 0.5, -0.5, 0.025, 2.5, 0.01


def kh_state(x, y):
    """McNally et al. (2012) eq. 1-4: density and x velocity of the smooth layers."""
    rm, um = 0.5 * (RHO1 - RHO2), 0.5 * (U1 - U2)
    lo, mid = y < 0.25, (y >= 0.5) & (y < 0.75)
    e1 = np.exp((y - 0.25) / LAYER)
    e2 = np.exp((0.25 - y) / LAYER)
    e3 = np.exp((y - 0.75) / LAYER)
    e4 = np.exp((0.75 - y) / LAYER)
    rho = np.where(lo, RHO1 - rm * e1, np.where(y < 0.5, RHO2 + rm * e2, np.where(mid, RHO2 + rm * e3, RHO1 - rm * e4)))
    u = np.where(lo, U1 - um * e1, np.where(y < 0.5, U2 + um * e2, np.where(mid, U2 + um * e3, U1 - um * e4)))
    return rho, u


def measure(run_dir):
    from pysph.solver.utils import get_files, load
    rows = []
    for name in get_files(run_dir):
        data = load(name)
        pa = data["arrays"]["fluid"]
        # volumes m / rho; a scheme that does not save m (TSPH, PSPH) sets h = hfact (m / rho)^(1/2),
        # so h^2 (McNally et al.'s own weights) is the volume up to a factor that cancels
        vol = pa.m / pa.rho if "m" in pa.output_property_arrays else pa.h ** 2
        rows.append((data["solver_data"]["t"], mode_amplitude(pa.x, pa.y, pa.v, vol),
                     float(pa.e.min())))
    rows.sort()
    print(f"# {run_dir}: N = {pa.get_number_of_particles()}")
    print("# t  mode_amplitude  min_e")
    for t, a, emin in rows:
        print(f"{t:.4f} {a:.6f} {emin:.4g}")
    # sphrun's metric: the mean relative error against the grid code's finest curve, t in [0, 2]
    ref = np.genfromtxt(REFERENCE, delimiter=",", names=True)
    t, a = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    sel = t <= 2.0 + 1e-9
    exact = np.interp(t[sel], ref["time"], ref[ref.dtype.names[-1]])
    print(f"# mean relative error against {ref.dtype.names[-1]}, t in [0, 2]: "
          f"{np.mean(np.abs(a[sel] - exact) / exact):.4f}")


def main():
    from pysph.base.nnps import DomainManager
    from pysph.base.utils import get_particle_array as gpa
    from pysph.solver.application import Application
    from pysph.sph.scheme import ADKEScheme, GasDScheme, GSPHScheme, SchemeChooser
    from pysph.sph.gas_dynamics.psph import PSPHScheme
    from pysph.sph.gas_dynamics.tsph import TSPHScheme
    from pysph.sph.wc.crksph import CRKSPHScheme

    class KH(Application):
        def add_user_options(self, group):
            group.add_argument("--nx", type=int, default=64, help="particles per side")
            group.add_argument("--tend", type=float, default=2.0, help="end time")

        def consume_user_options(self):
            self.nx = self.options.nx
            self.dx = 1.0 / self.nx
            self.hdx = 1.5

        def create_particles(self):
            s = self.dx * (np.arange(self.nx) + 0.5)  # cell centres, as PySPH's example and sphrun's lattice
            x, y = (a.ravel() for a in np.meshgrid(s, s, indexing="ij"))
            rho, u = kh_state(x, y)
            v = DVY * np.sin(4.0 * np.pi * x)
            e = P0 / ((GAMMA - 1.0) * rho)
            h = self.hdx * self.dx
            fluid = gpa(name="fluid", x=x, y=y, u=u, v=v, rho=rho, p=P0, e=e, m=self.dx * self.dx * rho, h=h,
                        h0=h)
            self.scheme.setup_properties([fluid])
            return [fluid]

        def create_domain(self):
            return DomainManager(xmin=0.0, xmax=1.0, ymin=0.0, ymax=1.0, periodic_in_x=True, periodic_in_y=True)

        def create_scheme(self):
            # the settings of PySPH's kelvin_helmholtz_instability.py, scheme by scheme
            return SchemeChooser(
                default="mpm",
                crksph=CRKSPHScheme(fluids=["fluid"], dim=2, rho0=0, c0=0, nu=0, h0=0, p0=0, gamma=GAMMA, cl=2,
                                    has_ghosts=True),
                adke=ADKEScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, alpha=0.1, beta=0.1, k=1.2,
                                eps=0.1, g1=0.1, g2=0.2, has_ghosts=True),
                mpm=GasDScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, kernel_factor=1.2, alpha1=1.0,
                               alpha2=0.1, beta=2.0, update_alpha1=True, update_alpha2=True, has_ghosts=True),
                gsph=GSPHScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, kernel_factor=1.5, g1=0.2, g2=0.4,
                                rsolver=2, interpolation=1, monotonicity=2, interface_zero=True, hybrid=False,
                                blend_alpha=2.0, niter=40, tol=1e-6, has_ghosts=True),
                psph=PSPHScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, hfact=1.2),
                tsph=TSPHScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, hfact=1.2),
            )

        def configure_scheme(self):
            dt = 1e-3  # the example's step at nx = 200: stable, and smaller than needed below it
            self.scheme.configure_solver(dt=dt, tf=self.options.tend, adaptive_timestep=self.options.scheme == "mpm",
                                         pfreq=50)

    KH().run()


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "--measure":
        for d in sys.argv[2:]:
            measure(d)
    else:
        main()
