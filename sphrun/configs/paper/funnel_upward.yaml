# Upward funnel: reproduces figure 5 (c), "extend the shape to upward funnel".
#
# The funnel is turned over (narrow opening at the top, wide at the bottom)
# and a block of stiff gas falls onto it under gravity.  Part of the fluid
# enters through the top opening, the rest lands on the outside of the walls
# and slides down them.  What to look at: the flow splitting at the opening,
# particles sliding on both faces of the two-sided walls without crossing
# them, everything collecting on the floor of the box.
name: funnel_upward
description: "3D upward funnel drop test (paper fig. 5c)"
dimension: 3
seed: 5
domain: {lo: [0.0, 0.0, 0.0], hi: [1.0, 1.0, 1.2]}
particles:
  spacing: 0.025
  blocks:
    - kind: lattice
      lo: [0.35, 0.35, 0.85]
      hi: [0.65, 0.65, 1.1]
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
  - kind: funnel            # upward: the opening at the top
    axis: [0.5, 0.5]
    top: 0.75
    bottom: 0.25
    top_half_width: 0.08
    bottom_half_width: 0.35
    sides: 4
    response: {restitution: 0.2, friction: 0.1}
  - kind: box
    lo: [0.0, 0.0, 0.0]
    hi: [1.0, 1.0, 1.2]
    response: {restitution: 0.2, friction: 0.1}
time: {end: 1.0, cfl: 0.25}
output: {frames: 40}
