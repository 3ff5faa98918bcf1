# Hydrostatic tank, 2D: water at rest, H = 1 m deep in a 1 m wide tank.
#
# Reference: the exact hydrostatic profile of the Tait fluid,
#   p(d) = p0 [(1 + (gamma - 1)/gamma rho0 g d / p0)^(gamma/(gamma - 1)) - 1],
# d = H - y the depth (sphrun.eos.tait_hydrostatic_pressure), which differs
# from the linear rho0 g d by 0.6 % at the bottom for these values.  The
# particles start from that profile (particles.blocks.0.hydrostatic) and
# settle for 1 s under gravity with some artificial viscosity.  The floor and
# side walls are three layers of boundary particles (their pressure is
# extrapolated from the fluid, Adami et al. 2012), so the fluid next to a wall
# has a full kernel.  What to look at: the pressure against depth after
# settling, away from the walls' first layer.
name: hydrostatic_tank
description: "2D tank at rest: pressure against the exact Tait profile"
dimension: 2
domain: {lo: [-0.2, -0.2], hi: [1.2, 1.5]}
particles:
  spacing: 0.02
  blocks:
    - {kind: lattice, lo: [0.0, 0.0], hi: [1.0, 1.0], hydrostatic: true}
    - {kind: lattice, lo: [-0.06, -0.06], hi: [1.06, 0.0], boundary: true}   # floor
    - {kind: lattice, lo: [-0.06, 0.0], hi: [0.0, 1.2], boundary: true}      # left wall
    - {kind: lattice, lo: [1.0, 0.0], hi: [1.06, 1.2], boundary: true}       # right wall
kernel: {hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 40.0, gamma: 7.0}
physics:
  gravity: [0.0, -9.81]
  artificial_viscosity: {alpha: 0.5, beta: 0.0}
time: {end: 1.0}
output: {frames: 10}
