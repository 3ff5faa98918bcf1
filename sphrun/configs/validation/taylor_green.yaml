# Taylor-Green vortex, 2D, Re = U L / nu = 100, in the periodic unit box.
#
#   u = -U exp(b t) cos(2 pi x) sin(2 pi y),  v = U exp(b t) sin(2 pi x) cos(2 pi y),
#   p = -rho0 U^2 exp(2 b t) (cos(4 pi x) + cos(4 pi y)) / 4,  b = -8 pi^2 / Re,
#
# an exact solution of the incompressible Navier-Stokes equations (Taylor &
# Green 1937).  The weakly compressible fluid (Tait, gamma = 1, c0 = 40 U:
# Mach 0.025, so the compressibility error ~ M^2 stays far below the
# discretisation error) starts from the exact fields; density by summation,
# Morris viscosity, no artificial viscosity.  Three choices keep the particles
# from collapsing into strings at the four saddle points, where the flow
# squeezes them along one axis: the Wendland C2 kernel (no pairing
# instability, h = 2 dx), the transport-velocity term (Adami, Hu & Adams
# 2013, p_b = rho0 c0^2), and a random shift of the lattice by up to 5 % of
# dx (a perfect lattice lines up into strings: at dx = 0.02 it loses a third
# of its energy by t = 0.3).  What to look at: the velocity amplitude decays
# as exp(b t), b = -0.790 /s.  Measured here to t = 1: decay-rate error
# 0.047 / 0.024 at dx = 0.04 / 0.02 (first order; the numerical decay is
# slightly too fast).
name: taylor_green
description: "2D Taylor-Green vortex, Re = 100, periodic box"
dimension: 2
domain: {lo: [0.0, 0.0], hi: [1.0, 1.0], periodic: [true, true]}
particles:
  spacing: 0.02
  blocks:
    - kind: lattice
      lo: [0.0, 0.0]
      hi: [1.0, 1.0]
      fields:
        velocity: ["-cos(2*pi*x) * sin(2*pi*y)", "sin(2*pi*x) * cos(2*pi*y)"]
        pressure: "-0.25 * (cos(4*pi*x) + cos(4*pi*y))"
      perturb: {position: 0.05}
kernel: {kind: wendland_c2, hdx: 2.0}
material:
  rho0: 1.0
  eos: {kind: tait, c0: 40.0, gamma: 1.0}
physics:
  density: summation
  artificial_viscosity: null
  viscosity: {nu: 0.01}
  transport_velocity: {background_pressure: 1600.0}   # rho0 c0^2
time: {end: 1.0}
output: {frames: 20}
