"""Switches of the general build: the constants :mod:`sphrun.engine.body` sees
when it is imported as it is (every term on, in 3D; equal to
``sphrun.engine.terms.general_spec().constants()``).  A generated engine
variant replaces the import of this module with its own constants."""

from .eos import TAIT
from .kernels import WENDLAND_C2

DIM = 3
SUMMATION = False
ENERGY = True
EOS = TAIT
AV = True
AV_SWITCH = 1
CONDUCTIVITY = 1
ENERGY_ASYMMETRIC = False
VISC = True
DENSITY_DIFFUSION = 1
BUOYANCY = True
ADAPTIVE_H = False
GRAD_H = False
PRESSURE_ENERGY = False
BOUNDARY_PARTICLES = True
SHIFTING = True
FREE_SLIP = True
MIRROR = True
TRANSPORT = True
PERIODIC_X = True
PERIODIC_Y = True
PERIODIC_Z = True
KERNEL = WENDLAND_C2
FLOAT32 = False
