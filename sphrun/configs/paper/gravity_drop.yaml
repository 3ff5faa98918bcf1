# Gravity drop, 10 particles: reproduces figure 3.
#
# Ten stiff-gas particles start in a small random cluster 0.6 m above the
# floor of a closed box and fall under gravity (the external force of section
# V-B).  What to look at: free fall at g until the floor (potential energy
# turns into kinetic energy at constant total), then bounces that lose energy
# with restitution 0.5, and a final state resting on the floor; the CFL number
# u_max dt / dx peaks at impact and stays below 1.
name: gravity_drop
description: "3D gravity drop, 10 particles (paper fig. 3)"
dimension: 3
seed: 3
domain: {lo: [0.0, 0.0, 0.0], hi: [1.0, 1.0, 1.0]}
particles:
  spacing: 0.05
  blocks:
    - kind: random
      lo: [0.45, 0.45, 0.6]
      hi: [0.56, 0.56, 0.71]
      count: 10
      perturb: {pressure: 0.01}
kernel: {kind: cubic_spline, hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 40.0, gamma: 7.0}
physics:
  density: continuity
  artificial_viscosity: {alpha: 0.5, beta: 1.0}
  gravity: [0.0, 0.0, -9.81]
boundaries:
  - kind: box
    lo: [0.0, 0.0, 0.0]
    hi: [1.0, 1.0, 1.0]
    response: {restitution: 0.5, friction: 0.2}
time: {end: 1.5, cfl: 0.25}
output: {frames: 60}
