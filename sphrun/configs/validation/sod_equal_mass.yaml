# Sod shock tube with equal-mass particles, 1D (Sod 1978): the usual SPH set-up.
#
# Left rho/p/u = 1/1/0, right 0.125/0.1/0, the jump at x = 0; the right-hand
# spacing is 8 times the left's, so every particle has the same mass.  The
# scheme: the pressure-energy formulation (Saitoh & Makino 2013), which sums
# the pressure from the neighbours' energies as the density is summed, so the
# contact stays sharp without the blip the summed density gives it; adaptive h
# from the last step's density at hdx 1 (the cubic B-spline sums to 1 over a
# lattice at h = dx; at 1.2 a lattice's summed density is 0.18 % high); a
# conductivity with the sound-speed signal for what is left of the blip, and a
# Cullen & Dehnen (2010) viscosity switch.  What to look at: a rarefaction
# running left, the contact near x = 0.19 and the shock near x = 0.35 at
# t = 0.2 (the exact Riemann solution, Toro ch. 4, sphrun.riemann); the L1
# density error over x in [-0.4, 0.4] and the largest |p - p*|/p* within 0.05
# of the contact.  Measured here (400 particles per half metre): L1 0.00346,
# blip 0.97 % (200 and 800 per half metre: 0.0062 and 1.8 %, 0.0021 and
# 0.46 %); the velocity's L1 error is 0.0087 (the star region is noisier than
# with the density formulation's 0.0073), the pressure's 0.0024 (0.0030).  The
# conductivity trades one for the other, and both targets hold
# only for alpha_u in about [0.21, 0.24]: 0.2 gives 0.0034 and 1.02 %, 0.25
# 0.0036 and 0.91 %, 0.02 0.0028 and 2.2 %.  With h solved with the density
# and Hopkins' (2013) grad-h terms (kernel.grad_h) the blip is smaller for the
# same error and the rarefaction worse: Price's signal at alpha_u 0.3 0.0036
# and 0.85 %, none 0.0035 and 2.2 %.  Part of the error is the start-up pulse
# the sharp initial jump sends ahead of the rarefaction (2.5 % in density at
# x = -0.25).  The density formulation (p = (gamma - 1) rho E) at its best here,
# grad-h, the sound signal at alpha_u 0.2 and a Morris & Monaghan switch:
# 0.0040 and 0.94 % (alpha_u 0.05: 0.0034 and 2.9 %; none 0.0031 and 11 %); the
# paper's scheme (eq. 16, lagged h, hdx 2): 0.0052 and 8.9 %.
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
kernel: {kind: cubic_spline, hdx: 1.0, adaptive: true}
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.4}
physics:
  density: summation
  energy_equation: true
  formulation: pressure_energy
  artificial_viscosity: {alpha: 1.0, beta: 2.0, switch: {kind: cullen_dehnen, alpha_min: 0.1}}
  artificial_conductivity: {alpha_u: 0.22, signal: sound}
boundaries:
  - {kind: plane, point: [-1.0], normal: [1.0], response: {restitution: 1.0}}
  - {kind: plane, point: [1.0], normal: [-1.0], response: {restitution: 1.0}}
time: {end: 0.2, cfl: 0.25}
output: {frames: 20}
