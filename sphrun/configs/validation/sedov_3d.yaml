# Sedov-Taylor point blast in 3D (Sedov 1959; Taylor 1950): ideal gas, gamma = 5/3, at t = 0.05.
#
# A unit energy E = 1 is put into a uniform gas (rho = 1, p = 1e-5) as a narrow
# Gaussian of the thermal energy per unit mass, e = 1.5e-5 + E / (rho pi^(3/2) s^3)
# exp(-r^2 / s^2), s = 0.05 (1.5 spacings at 30^3 particles), in a periodic
# unit box (no walls, so the total energy is kept).  The similarity solution:
# a spherical shock at R = xi0 (E t^2 / rho)^(1/5), xi0 = 1.15167, 0.3475 at
# t = 0.05, behind it the density jump (gamma + 1)/(gamma - 1) = 4 falling to 0
# at the centre.  What to look at: the shell's radius and the spherically
# averaged peak density against the exact ones (sphrun.validation), with the
# scheme of the 2D case (lagged h, the asymmetric energy equation, constant
# alpha).  The centre empties: h is held at kernel.h_max there (warned of).
# Measured here: radius -5.1 %, peak 51 % of exact at 30^3 (-5.0 %, 40 % at
# 20^3; -2.8 %, 60 % at 40^3, 64,000 particles, about 5 minutes on 2 cores).
# The exact solution averaged in the same bins, one spacing wide, shows only
# 64 % at 30^3 (61 % at 20^3, 73 % at 40^3), and the parabola through them
# reads its radius 0.9 % short (sphrun.sedov; the case's details).  On a
# face-centred cubic lattice (arrangement: fcc, 27,436 particles) the radius
# is -4.3 % and the peak 49 %.  The total energy drifts by -6.3e-4 in the 128
# steps at Courant 0.25, beyond the 1e-4 the case checks (the 2D case meets
# it at Courant 0.1, 2.5 times its steps); this case fails its radius and
# peak at 30^3 whatever the time step, so it keeps 0.25 and reports all three.
name: sedov_3d
description: "3D Sedov-Taylor point blast, ideal gas gamma 5/3, t = 0.05"
dimension: 3
seed: 0
domain: {lo: [-0.5, -0.5, -0.5], hi: [0.5, 0.5, 0.5], periodic: [true, true, true]}
particles:
  spacing: 0.03333333333333333   # 30^3 particles
  blocks:
    - kind: lattice
      lo: [-0.5, -0.5, -0.5]
      hi: [0.5, 0.5, 0.5]
      density: 1.0
      fields: {energy: "1.5e-5 + 1436.6969770013322 * exp(-(x**2 + y**2 + z**2) / 0.0025)"}
kernel: {kind: cubic_spline, hdx: 1.2, adaptive: true}
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.6666666666666667}
physics:
  density: summation
  energy_equation: true
  energy_form: asymmetric
  artificial_viscosity: {alpha: 1.0, beta: 2.0}
time: {end: 0.05, cfl: 0.25}
output: {frames: 5}
