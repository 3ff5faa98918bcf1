# Funnel drop test: the paper's figure 4 (c) and (d).
#
# A block of stiff gas (Tait, rho0 = 1000 kg/m^3) starts inside a downward,
# square funnel and drains under gravity through its opening into a closed
# box below.  What to look at: the fluid narrowing through the opening, no
# particle crossing the funnel walls or leaving the box, density deviation
# staying at a few per cent (c0 = 10x the ~4.5 m/s fall speed), and the CFL
# number u_max dt / dx staying well below 1.
name: funnel
description: "3D funnel drop test (paper fig. 4c-d)"
dimension: 3
seed: 1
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
  - kind: funnel            # downward: wide at the top, opening at the bottom
    axis: [0.5, 0.5]
    top: 1.0
    bottom: 0.6
    top_half_width: 0.4
    bottom_half_width: 0.1
    sides: 4
    response: {restitution: 0.2, friction: 0.1}
  - kind: box               # the container that catches the fluid
    lo: [0.0, 0.0, 0.0]
    hi: [1.0, 1.0, 1.2]
    response: {restitution: 0.2, friction: 0.1}
time: {end: 1.0, cfl: 0.25}
output: {frames: 40}
probes:                     # the mass flow rate through the opening (kg/s; its time integral: the mass drained)
  - {name: outflow, quantity: flux, at: [0.5, 0.5, 0.6], normal: [0.0, 0.0, -1.0], radius: 0.15, every: 0.005}
