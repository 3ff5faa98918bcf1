# Funnel with a pivot at the bottom: reproduces figure 5 (d).
#
# The drop test of figure 4 (c, d) with a pyramid-shaped pivot below the
# funnel's opening: the jet leaving the funnel hits the apex and splits over
# its faces.  What to look at: the jet dividing at the pivot, no particle
# inside the pivot, the fluid spreading over the floor of the box.
name: funnel_pivot
description: "3D funnel drop test with a pivot below the opening (paper fig. 5d)"
dimension: 3
seed: 6
domain: {lo: [0.0, 0.0, 0.0], hi: [1.0, 1.0, 1.2]}
particles:
  spacing: 0.025
  blocks:
    - kind: lattice
      lo: [0.25, 0.25, 0.85]
      hi: [0.75, 0.75, 1.05]
      perturb: {pressure: 0.01}
kernel: {kind: cubic_spline, hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 45.0, gamma: 7.0}
physics:
  density: continuity
  artificial_viscosity: {alpha: 0.1, beta: 0.0}
  gravity: [0.0, 0.0, -9.81]
boundaries:
  - kind: funnel
    axis: [0.5, 0.5]
    top: 1.0
    bottom: 0.6
    top_half_width: 0.4
    bottom_half_width: 0.1
    sides: 4
    response: {restitution: 0.2, friction: 0.1}
  - kind: pivot
    axis: [0.5, 0.5]
    apex: 0.35
    base: 0.0
    half_width: 0.2
    sides: 4
    response: {restitution: 0.2, friction: 0.1}
  - kind: box
    lo: [0.0, 0.0, 0.0]
    hi: [1.0, 1.0, 1.2]
    response: {restitution: 0.2, friction: 0.1}
time: {end: 1.2, cfl: 0.25}
output: {frames: 48}
