# Stability run, 10 particles: reproduces the smallest stability run of section V-B.
#
# Stiff gas (Tait, rho0 = 1000 kg/m^3) placed at random in a cube with a mean
# spacing of 5 cm, with small random differences in pressure (1 % of p0) and
# thermal energy (5 %), and no external force, as in section V-B.  The
# particles start to move only because of those differences.  What to look at:
# the particles spread a little and settle ("steady state"), the velocities
# stay small, the CFL number u_max dt / dx stays far below 1, total energy
# (kinetic + elastic + thermal) drifts by well under 1 % and density stays
# within a few per cent of rho0.
name: stability_10
description: "3D stability run, 10 particles, no external force"
dimension: 3
seed: 10
domain: {lo: [0.0, 0.0, 0.0], hi: [1.0, 1.0, 1.0]}
particles:
  spacing: 0.05
  blocks:
    - kind: random
      lo: [0.4461, 0.4461, 0.4461]
      hi: [0.5538, 0.5538, 0.5538]
      count: 10
      energy: 1000.0
      perturb: {pressure: 0.01, energy: 0.05}
kernel: {kind: cubic_spline, hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 20.0, gamma: 7.0}
physics:
  density: continuity
  energy_equation: true
  artificial_viscosity: {alpha: 0.5, beta: 1.0}
boundaries:
  - kind: box
    lo: [0.0, 0.0, 0.0]
    hi: [1.0, 1.0, 1.0]
    response: {restitution: 0.5}
time: {end: 2.0, cfl: 0.25}
output: {frames: 40}
