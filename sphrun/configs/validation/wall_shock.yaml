# Wall shock, 1D (Noh 1987; the set-up of PySPH's wallshock example): a cold
# ideal gas (rho 1, p 4e-7, gamma 1.4) streams at u = 1 into a wall at x = 0.
# A shock runs back into the stream at s = rho u / (rho* - rho) = 0.2 and
# leaves the gas at rest behind it at rho* = 6, p* = 1.2, e* = 0.5 (the exact
# solution is that of two equal streams colliding, sphrun.riemann).  The wall
# is a mirror: the particles near it see their neighbours' images, so the gas
# up to the wall has full kernel support (without it the particles bounce off
# a bare plane and the gas at the wall sits at a third of rho*).  The scheme is
# h solved with the density and the grad-h terms at hdx 1 (the cubic B-spline
# sums to 1 over a lattice at h = dx), a Morris & Monaghan viscosity switch and
# an artificial conductivity with the sound-speed signal (Noh 1987's heat
# flux: it acts in the gas at rest behind the shock, where Price's pressure
# signal sees an even pressure and leaves the overheated particles be).
# What to look at: the density plateau at 6 up to the wall and the dip and
# energy excess of the few particles at the wall ("wall heating", the error
# every SPH and grid scheme shows on this problem).  The spacing of PySPH's
# example: 500 particles over 0.2 m.  Measured here (L1 density over the
# 0.2 m next to the wall, the wall particle's density dip): 0.0040 and 0.26 %
# at alpha_u 2 (shipped); alpha_u 1 0.0042 and 0.64 %; alpha_u 4 0.0036 and
# 0.01 %; Price's pressure signal 0.0045 and 4.6 %; at hdx 1.2 0.0103 and
# 7.4 %; a bare plane (mirror: false) 0.045 and 63 %.  PySPH 1.0b2 on the same
# work (benchmarks/pysph_wall_shock.py): ADKE 0.0071 and 0.29 %, GSPH 0.0101
# and 0.004 %, MPM 0.0099 and 14 %.
name: wall_shock
description: "1D wall shock: a cold gas streaming into a mirror wall, t = 0.4"
dimension: 1
domain: {lo: [-1.0], hi: [0.1]}
particles:
  spacing: 0.0004
  blocks:
    - {kind: lattice, lo: [-0.8], hi: [0.0], density: 1.0, pressure: 4.0e-7, velocity: [1.0]}
kernel: {kind: cubic_spline, hdx: 1.0, adaptive: true, grad_h: true}
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.4}
physics:
  density: summation
  energy_equation: true
  artificial_viscosity: {alpha: 1.0, beta: 2.0, switch: {alpha_min: 0.1}}
  artificial_conductivity: {alpha_u: 2.0, signal: sound}
boundaries:
  - {kind: plane, point: [0.0], normal: [-1.0], response: {restitution: 1.0}, mirror: true}
time: {end: 0.4, cfl: 0.25}
output: {frames: 8}
