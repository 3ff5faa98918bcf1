# Ballistic drop and bounce of one particle on a plane, restitution e = 0.8.
#
# Exact: free fall y = y0 - g t^2 / 2 until the impact at t1 = sqrt(2 y0 / g);
# each bounce sends the particle up at e times its impact speed, so the k-th
# rebound height is e^(2k) y0 and the flights last 2 e^k sqrt(2 y0 / g).
# A single particle has no neighbours, so only gravity and the plane act: this
# tests the leap-frog integrator (exact for constant acceleration) and the
# collision response of section IV-D.  What to look at: the trajectory over
# three bounces against the exact one.
name: ballistic
description: "single particle: drop and bounce on a plane, e = 0.8"
dimension: 2
domain: {lo: [-1.0, -0.5], hi: [1.0, 1.5]}
particles:
  spacing: 0.05
  blocks:
    - {kind: points, positions: [[0.0, 1.0]]}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 10.0}
physics:
  gravity: [0.0, -9.81]
  artificial_viscosity: null
boundaries:
  - {kind: plane, point: [0.0, 0.0], normal: [0.0, 1.0], response: {restitution: 0.8}}
time: {end: 2.0}
output: {frames: 400}
