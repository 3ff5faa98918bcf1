# Dam break, 2D: a water column L wide and 2L high collapses in a tank 4L
# wide (L = 1 m), the geometry of Martin & Moyce (1952) and Koshizuka & Oka
# (1996).  Reference: the surge-front position Z/L against T = t sqrt(2g/L)
# measured by Koshizuka & Oka (Nucl. Sci. Eng. 123, 421-434, 1996), their
# experimental points (sphrun/validation.py).  Stiff gas (c0 = 10 sqrt(2 g 2L)),
# continuity density from the exact hydrostatic start, Monaghan artificial
# viscosity; floor and walls are three layers of boundary particles.  The
# run goes on past the impact on the far wall to T = 8.  What to look at: the front against the experiment for T <= 2.7.
name: dam_break
description: "2D dam break (L x 2L column, 4L tank), front against Koshizuka & Oka 1996"
dimension: 2
domain: {lo: [-0.2, -0.2], hi: [4.2, 8.0]}
particles:
  spacing: 0.02
  blocks:
    - {kind: lattice, lo: [0.0, 0.0], hi: [1.0, 2.0], hydrostatic: true}
    - {kind: lattice, lo: [-0.06, -0.06], hi: [4.06, 0.0], boundary: true}   # floor
    - {kind: lattice, lo: [-0.06, 0.0], hi: [0.0, 4.0], boundary: true}      # left wall
    - {kind: lattice, lo: [4.0, 0.0], hi: [4.06, 4.0], boundary: true}       # right wall
kernel: {hdx: 1.3}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 63.0, gamma: 7.0}
physics:
  gravity: [0.0, -9.81]
  artificial_viscosity: {alpha: 0.1, beta: 0.0}
time: {end: 1.806}   # T = t sqrt(2 g / L) = 8
output: {frames: 160}
