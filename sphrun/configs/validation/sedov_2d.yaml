# Sedov-Taylor point blast in 2D (Sedov 1959; Taylor 1950): ideal gas, gamma = 1.4, at t = 0.1.
#
# A unit energy E = 1 is put into a uniform gas (rho = 1, p = 1e-5) as a narrow
# Gaussian of the thermal energy per unit mass, e = 2.5e-5 + E / (rho pi s^2)
# exp(-r^2 / s^2), s = 0.02 (two spacings at 100 x 100 particles), in a
# periodic unit box (no walls, so the total energy is kept).  The similarity
# solution: a cylindrical shock at R = xi0 (E t^2 / rho)^(1/4), xi0 = 1.00402,
# 0.3175 at t = 0.1, behind it the density jump (gamma + 1)/(gamma - 1) = 6
# falling to 0 at the centre.  What to look at: the ring's radius and the
# azimuthally averaged peak density against the exact ones (sphrun.validation,
# with the exact profiles of sphrun.sedov).  The particles start on a
# hexagonal lattice (93 x 108, equal masses): on a square one the blast shoots
# jets of particles ahead of the shock along the lattice's diagonals.
# Measured here (lagged h, the asymmetric energy equation, constant alpha):
#   spacing  radius   peak    the exact solution in the same bins   (square lattice)
#   0.02     -1.0 %   59 %    72 %                                   -1.6 %, 60 %
#   0.01     -1.1 %   73 %    82 %                                   -1.5 %, 73 %
#   0.005    -2.1 %   79 %    83 %                                   -2.1 %, 81 %
# The peak is a mean over bins one spacing wide, and behind the shock the exact
# density falls from 6 to 4.6 within 2 % of R, so even the exact solution
# averaged in these bins shows 82 % at 100 x 100 (third column), and the
# parabola through its bins reads its radius 1.6 % short there (3.1 % at
# 50 x 50, 0.7 % at 200 x 200): the radius error carries that much of the
# measurement's own (the case's details give both).  The peak is held down
# by the viscosity's quadratic term: at 100 x 100, alpha/beta 1/2 (the
# standard, shipped) 73 %, 0.75/1.5 76 %, 0.5/2 76 %, 1/1 77 %, 0.5/1 79 %
# (L1 profile 0.15 against 0.18), 0.5/0.5 76 % with twice the noise.  On the
# square lattice eq. 16's symmetric energy form drives a particle's energy
# below 0 at 50 x 50 (on the hexagonal one it stays positive there: radius
# -2.5 %, peak 59 %); grad-h terms give 63 %, with conductivity and the
# viscosity switch 60 %.  A glass start (random points relaxed to a density
# spread of 0.5 %) gives 72 % (76 % at 0.5/1): the lattice is not what holds
# the mean down.  The centre empties: h is held at kernel.h_max there
# (warned of).  Courant 0.1: the pair terms conserve the total energy, the
# time step does not, and the case asks for 1e-4 of it: drift -2.4e-4 at
# Courant 0.25, -1.0e-4 at 0.15, -5.0e-5 at 0.1 (2,971 steps; radius and
# peak unchanged, -1.1 % and 73 %).
name: sedov_2d
description: "2D Sedov-Taylor point blast, ideal gas, t = 0.1"
dimension: 2
seed: 0
domain: {lo: [-0.5, -0.5], hi: [0.5, 0.5], periodic: [true, true]}
particles:
  spacing: 0.01              # 10,044 particles (93 x 108 hexagonal, as 100 x 100)
  blocks:
    - kind: lattice
      lo: [-0.5, -0.5]
      hi: [0.5, 0.5]
      arrangement: hexagonal
      density: 1.0
      fields: {energy: "2.5e-5 + 795.7747154594767 * exp(-(x**2 + y**2) / 0.0004)"}
kernel: {kind: cubic_spline, hdx: 1.2, adaptive: true}
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.4}
physics:
  density: summation
  energy_equation: true
  energy_form: asymmetric
  artificial_viscosity: {alpha: 1.0, beta: 2.0}
time: {end: 0.1, cfl: 0.1}
output: {frames: 10}
