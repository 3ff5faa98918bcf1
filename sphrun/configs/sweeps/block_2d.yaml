# Cost-scaling scene, 2D: a 1 m block of stiff gas at rest on the floor of a
# closed box under gravity (the start of a dam break; as `sphrun bench`),
# h = 1.3 dx.  The spacing sets the particle count: (1 / spacing)^2.
name: block_2d
dimension: 2
domain: {lo: [0.0, 0.0], hi: [2.0, 1.5]}
particles:
  spacing: 0.01
  blocks:
    - {kind: lattice, lo: [0.0, 0.0], hi: [1.0, 1.0]}
kernel: {kind: cubic_spline, hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 45.0, gamma: 7.0}
physics:
  gravity: [0.0, -9.81]
  artificial_viscosity: {alpha: 0.1, beta: 0.0}
boundaries:
  - {kind: box, lo: [0.0, 0.0], hi: [2.0, 1.5]}
time: {end: 10.0}
output: {frames: 1}
