# Sod shock tube with equal-mass particles, 1D (Sod 1978): the usual SPH set-up.
#
# Left rho/p/u = 1/1/0, right 0.125/0.1/0, the jump at x = 0; the right-hand
# spacing is 8 times the left's, so every particle has the same mass.  The
# scheme: h solved with the density each step and the grad-h terms (Springel &
# Hernquist 2002) at hdx 1 (the cubic B-spline sums to 1 over a lattice at
# h = dx; at 1.2 a lattice's summed density is 0.18 % high), an artificial
# conductivity with the sound-speed signal (alpha_u 0.2) so the contact carries
# no pressure blip, and a Morris & Monaghan (1997) viscosity switch so the
# viscosity acts in the shock and decays elsewhere.  What to look at: a
# rarefaction running left, the contact near x = 0.19 and the shock near
# x = 0.35 at t = 0.2 (the exact Riemann solution, Toro ch. 4, sphrun.riemann);
# the L1 density error over x in [-0.4, 0.4] and the largest |p - p*|/p* within
# 0.05 of the contact.  Measured here (400 particles per half metre): L1 0.0040,
# blip 0.94 %.  The conductivity trades one for the other: Price's pressure
# signal (alpha_u 1) 0.0038 and 2.0 %; the sound signal at alpha_u 0.05 0.0034
# and 2.9 %; none 0.0031 and 11 %.  At hdx 1.2 with Price's signal: 0.0049 and
# 2.6 %; the paper's scheme (eq. 16, lagged h, hdx 2): 0.0052 and 8.9 %.
name: sod_equal_mass
description: "1D Sod shock tube, equal-mass particles, ideal gas, t = 0.2"
dimension: 1
seed: 0
domain: {lo: [-1.1], hi: [1.1]}
particles:
  spacing: 0.00125   # left state: 400 particles per half metre
  blocks:
    - {kind: lattice, lo: [-1.0], hi: [0.0], density: 1.0, pressure: 1.0}
    - {kind: lattice, lo: [0.0], hi: [1.0], density: 0.125, pressure: 0.1, spacing_factor: 8.0}
kernel: {kind: cubic_spline, hdx: 1.0, adaptive: true, grad_h: true}
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.4}
physics:
  density: summation
  energy_equation: true
  artificial_viscosity: {alpha: 1.0, beta: 2.0, switch: {alpha_min: 0.1}}
  artificial_conductivity: {alpha_u: 0.2, signal: sound}
boundaries:
  - {kind: plane, point: [-1.0], normal: [1.0], response: {restitution: 1.0}}
  - {kind: plane, point: [1.0], normal: [-1.0], response: {restitution: 1.0}}
time: {end: 0.2, cfl: 0.25}
output: {frames: 20}
