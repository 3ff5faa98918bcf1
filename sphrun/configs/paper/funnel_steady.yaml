# Funnel boundary test, steady state: reproduces figure 4 (a) and (b).
#
# A block of stiff gas sits inside a downward, square funnel (two-sided walls)
# with no external force; small pressure differences set it moving, and the
# funnel walls must hold it: the particles spread until they touch the walls
# and settle.  What to look at: no particle crosses a funnel wall, the motion
# dies down (kinetic energy decays through the artificial viscosity and the
# wall restitution), density stays within a few per cent of rho0.
name: funnel_steady
description: "3D funnel container, no external force (paper fig. 4a-b)"
dimension: 3
seed: 4
domain: {lo: [0.0, 0.0, 0.0], hi: [1.0, 1.0, 1.2]}
particles:
  spacing: 0.025
  blocks:
    - kind: lattice
      lo: [0.3, 0.3, 0.75]
      hi: [0.7, 0.7, 0.95]
      perturb: {pressure: 0.02}
kernel: {kind: cubic_spline, hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 20.0, gamma: 7.0}
physics:
  density: continuity
  artificial_viscosity: {alpha: 0.5, beta: 1.0}
boundaries:
  - kind: funnel
    axis: [0.5, 0.5]
    top: 1.0
    bottom: 0.6
    top_half_width: 0.4
    bottom_half_width: 0.1
    sides: 4
    response: {restitution: 0.2, friction: 0.1}
  - kind: box
    lo: [0.0, 0.0, 0.0]
    hi: [1.0, 1.0, 1.2]
    response: {restitution: 0.2, friction: 0.1}
time: {end: 1.0, cfl: 0.25}
output: {frames: 40}
