# Strong blast tube, 1D (Toro 2009, test 3): ideal gas, gamma = 1.4, at t = 0.012.
#
# Density 1 on both sides, pressure 1000 on the left and 0.01 on the right,
# the jump at x = 0, equal spacing (so equal masses); the tube runs to +-1.  A
# rarefaction runs left, the contact (x = 0.235) and the shock (x = 0.282)
# enclose a thin shell of density 5.999; p* = 460.9.  Eq. 16's symmetric energy
# equation drives the first particles right of the contact to a negative
# thermal energy (the positivity check stops such a run); the asymmetric form,
# dE_i = p_i/rho_i^2 drho_i, keeps every particle's energy positive.  What to
# look at: the L1 density error over x in [-0.4, 0.4], the shell density and
# the shock position against the exact Riemann solution (sphrun.riemann).
# Measured here: L1 0.0055 with h solved with the density (grad-h) at hdx 1
# (0.0078 at hdx 1.2, where a lattice's summed density is 0.18 % high: the
# cubic B-spline sums to 1 over a lattice only at h = dx or dx/2); 0.0180 with
# the lagged h at hdx 2; with the symmetric eq. 16 the run stops within its
# first steps (thermal energy <= 0 next to the contact).
name: blast_tube
description: "1D strong blast (Toro test 3), ideal gas, t = 0.012"
dimension: 1
seed: 0
domain: {lo: [-1.1], hi: [1.1]}
particles:
  spacing: 0.00125   # 400 particles per half metre
  blocks:
    - {kind: lattice, lo: [-1.0], hi: [0.0], density: 1.0, pressure: 1000.0}
    - {kind: lattice, lo: [0.0], hi: [1.0], density: 1.0, pressure: 0.01}
kernel: {kind: cubic_spline, hdx: 1.0, adaptive: true, grad_h: true}   # h solved with rho, grad-h terms
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.4}
physics:
  density: summation
  energy_equation: true
  energy_form: asymmetric
  artificial_viscosity: {alpha: 1.0, beta: 2.0}
boundaries:
  - {kind: plane, point: [-1.0], normal: [1.0], response: {restitution: 1.0}}
  - {kind: plane, point: [1.0], normal: [-1.0], response: {restitution: 1.0}}
time: {end: 0.012, cfl: 0.25}
output: {frames: 12}
