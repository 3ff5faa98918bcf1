# Sod shock tube, 1D (Sod 1978): ideal gas, gamma = 1.4, at t = 0.2.
#
# Left state rho/p/u = 1/1/0, right 0.125/0.1/0, the jump at x = 0.  The
# density follows from summation (eq. 2) with adaptive smoothing lengths
# (h_i = 2 m_i / rho_i, so h follows the density: long on the right, short in
# the shock), the energy equation (eq. 16) and Monaghan's artificial viscosity
# capture the shock.  The right state's spacing is 1.5 times the left's, so
# the masses differ by 5.3 rather than 8: with equal spacing (mass ratio 8)
# the contact holds a pressure step (p = 0.314 left of it, 0.2995 right of it
# with a fixed h) that does not shrink with resolution.  What to look at: a
# rarefaction running left, the contact near x = 0.19 and the shock near
# x = 0.35 at t = 0.2 (the exact Riemann solution, Toro ch. 4,
# sphrun.riemann); the tube runs to +-1 so that what the end walls send in
# stays outside the error window [-0.4, 0.4].  Measured here: L1 density
# error 0.0117 / 0.0058 / 0.0030 / 0.0015 at 100 / 200 / 400 / 800 particles
# per half metre on the left (observed order 1.0); p* = 0.3031, u* = 0.9274
# at 800 (exact 0.30313, 0.92745).
name: sod
description: "1D Sod shock tube, ideal gas, t = 0.2"
dimension: 1
seed: 0
domain: {lo: [-1.1], hi: [1.1]}
particles:
  spacing: 0.00125   # left state: 400 particles per half metre
  blocks:
    - {kind: lattice, lo: [-1.0], hi: [0.0], density: 1.0, pressure: 1.0}
    - {kind: lattice, lo: [0.0], hi: [1.0], density: 0.125, pressure: 0.1, spacing_factor: 1.5}
kernel: {kind: cubic_spline, hdx: 2.0, adaptive: true}   # 1D: h = 2 m/rho (8 neighbours); 1.3 leaves too few
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.4}
physics:
  density: summation
  energy_equation: true
  artificial_viscosity: {alpha: 1.0, beta: 2.0}
boundaries:
  - {kind: plane, point: [-1.0], normal: [1.0], response: {restitution: 1.0}}
  - {kind: plane, point: [1.0], normal: [-1.0], response: {restitution: 1.0}}
time: {end: 0.2, cfl: 0.25}
output: {frames: 20}
