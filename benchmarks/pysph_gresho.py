"""The Gresho-Chan vortex in PySPH, for the side-by-side with sphrun's
``gresho`` validation case (same lattice, same initial state, same metric).

PySPH is a measurement here, not a dependency: ``pip install pysph`` in a
separate environment, then

    python benchmarks/pysph_gresho.py --scheme mpm --nx 50 -d /tmp/pysph_gresho_mpm

and read the error with ``python benchmarks/pysph_gresho.py --measure DIR``
(this part needs only numpy and h5py or PySPH's own file reader).  The
metric is sphrun's (``sphrun.validation.gresho_error``): the mean
|v_phi - v_exact(r)| over the particles with r < 0.5 at the last output.
"""

import sys

import numpy as np

GAMMA = 5.0 / 3.0


def gresho_velocity(r):
    return np.where(r < 0.2, 5.0 * r, np.where(r < 0.4, 2.0 - 5.0 * r, 0.0))


def gresho_pressure(r):
    with np.errstate(divide="ignore"):
        return np.where(r < 0.2, 5.0 + 12.5 * r * r,
                        np.where(r < 0.4, 9.0 + 12.5 * r * r - 20.0 * r + 4.0 * np.log(np.maximum(5.0 * r, 1e-300)),
                                 3.0 + 4.0 * np.log(2.0)))


def l1_error(x, y, u, v):
    r = np.hypot(x, y)
    vphi = (x * v - y * u) / np.where(r > 0, r, 1.0)
    sel = r < 0.5
    return float(np.mean(np.abs(vphi - gresho_velocity(r))[sel]))


def measure(run_dir):
    from pysph.solver.utils import get_files, load
    last = get_files(run_dir)[-1]
    data = load(last)
    pa = data["arrays"]["fluid"]
    t = data["solver_data"]["t"]
    print(f"{run_dir}: t = {t:.4f}, mean |v_phi - v_exact| (r < 0.5) = {l1_error(pa.x, pa.y, pa.u, pa.v):.4f}, "
          f"N = {pa.get_number_of_particles()}")


def main():
    from pysph.base.nnps import DomainManager
    from pysph.base.utils import get_particle_array as gpa
    from pysph.solver.application import Application
    from pysph.sph.scheme import ADKEScheme, GasDScheme, GSPHScheme, SchemeChooser

    class Gresho(Application):
        def add_user_options(self, group):
            group.add_argument("--nx", type=int, default=50, help="particles per side")
            group.add_argument("--hdx", type=float, default=1.2, help="h / dx")

        def consume_user_options(self):
            self.nx = self.options.nx
            self.dx = 1.0 / self.nx
            self.hdx = self.options.hdx

        def create_particles(self):
            s = -0.5 + self.dx * (np.arange(self.nx) + 0.5)   # sphrun's lattice: cell centres
            x, y = (a.ravel() for a in np.meshgrid(s, s, indexing="ij"))
            r = np.hypot(x, y)
            w = np.where(r > 0, gresho_velocity(r) / np.where(r > 0, r, 1.0), 0.0)
            rho = np.ones_like(x)
            p = gresho_pressure(r)
            e = p / ((GAMMA - 1.0) * rho)
            m = self.dx * self.dx * rho
            h = self.hdx * self.dx
            fluid = gpa(name="fluid", x=x, y=y, u=-w * y, v=w * x, rho=rho, p=p, e=e, m=m, h=h, h0=h)
            self.scheme.setup_properties([fluid])
            return [fluid]

        def create_domain(self):
            return DomainManager(xmin=-0.5, xmax=0.5, ymin=-0.5, ymax=0.5, periodic_in_x=True, periodic_in_y=True)

        def create_scheme(self):
            # each scheme with the settings of PySPH's own gas_dynamics examples (sedov.py, kelvin_helmholtz_instability.py)
            schemes = dict(
                mpm=GasDScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, kernel_factor=1.2, alpha1=1.0,
                               alpha2=0.1, beta=2.0, adaptive_h_scheme="mpm", update_alpha1=True,
                               update_alpha2=True),
                adke=ADKEScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, alpha=0.1, beta=0.1, k=1.2,
                                eps=0.1, g1=0.1, g2=0.2),
                gsph=GSPHScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, kernel_factor=1.5, g1=0.2, g2=0.4,
                                rsolver=2, interpolation=1, monotonicity=2, interface_zero=True, hybrid=False,
                                blend_alpha=2.0, niter=40, tol=1e-6),
            )
            from pysph.sph.gas_dynamics.magma2 import MAGMA2Scheme
            from pysph.sph.gas_dynamics.psph import PSPHScheme
            from pysph.sph.gas_dynamics.tsph import TSPHScheme
            schemes["psph"] = PSPHScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, hfact=1.2)
            schemes["tsph"] = TSPHScheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, hfact=1.2)
            schemes["magma2"] = MAGMA2Scheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, ndes=40)
            # as PySPH's sedov.py: without the reconstruction (with it, MAGMA2 fails on this lattice)
            schemes["magma2_r0"] = MAGMA2Scheme(fluids=["fluid"], solids=[], dim=2, gamma=GAMMA, ndes=40,
                                                reconstruction_order=0)
            return SchemeChooser(default="mpm", **schemes)

        def configure_scheme(self):
            # dt from the sound speed (c <= 3.1) at CFL 0.25 of h, as sphrun's convective limit
            dt = 0.25 * self.hdx * self.dx / 3.1
            self.scheme.configure_solver(dt=dt, tf=1.0, adaptive_timestep=False, pfreq=10 ** 9)

    Gresho().run()


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "--measure":
        for d in sys.argv[2:]:
            measure(d)
    else:
        main()
