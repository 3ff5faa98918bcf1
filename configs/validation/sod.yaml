# Sod shock tube, 1D (Sod 1978): ideal gas, gamma = 1.4, at t = 0.2.
#
# Left state rho/p/u = 1/1/0, right 0.125/0.1/0, the jump at x = 0.  Both
# sides use the same particle spacing, so the masses carry the density jump
# (m = rho dx) and one smoothing length serves both; the density follows from
# summation (eq. 2) and the energy equation (eq. 16) with Monaghan's
# artificial viscosity captures the shock.  What to look at: a rarefaction
# running left, the contact near x = 0.19 and the shock near x = 0.35 at
# t = 0.2 (the exact Riemann solution, Toro ch. 4); the walls at +-0.5 are
# not reached by then.  Measured here at 400 particles: p* = 0.313, u* =
# 0.917, rho*L = 0.437, rho*R = 0.261 (exact: 0.303, 0.927, 0.426, 0.266).
name: sod
description: "1D Sod shock tube, ideal gas, t = 0.2"
dimension: 1
seed: 0
domain: {lo: [-0.6], hi: [0.6]}
particles:
  spacing: 0.0025
  blocks:
    - {kind: lattice, lo: [-0.5], hi: [0.0], density: 1.0, pressure: 1.0}
    - {kind: lattice, lo: [0.0], hi: [0.5], density: 0.125, pressure: 0.1}
kernel: {kind: cubic_spline, hdx: 2.0}   # 1D: h = 2 dx (8 neighbours); 1.3 dx leaves too few
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.4}
physics:
  density: summation
  energy_equation: true
  artificial_viscosity: {alpha: 1.0, beta: 2.0}
boundaries:
  - {kind: plane, point: [-0.5], normal: [1.0], response: {restitution: 1.0}}
  - {kind: plane, point: [0.5], normal: [-1.0], response: {restitution: 1.0}}
time: {end: 0.2, cfl: 0.25}
output: {frames: 20}
