# Cost-scaling scene, 3D: as block_2d.yaml, a 1 m cube of stiff gas at rest
# in a closed box under gravity; (1 / spacing)^3 particles.
name: block_3d
dimension: 3
domain: {lo: [0.0, 0.0, 0.0], hi: [2.0, 2.0, 1.5]}
particles:
  spacing: 0.1
  blocks:
    - {kind: lattice, lo: [0.0, 0.0, 0.0], hi: [1.0, 1.0, 1.0]}
kernel: {kind: cubic_spline, hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 45.0, gamma: 7.0}
physics:
  gravity: [0.0, 0.0, -9.81]
  artificial_viscosity: {alpha: 0.1, beta: 0.0}
boundaries:
  - {kind: box, lo: [0.0, 0.0, 0.0], hi: [2.0, 2.0, 1.5]}
time: {end: 10.0}
output: {frames: 1}
