# Dam break, 2D, with the pressure on the downstream wall: the set-up of
# Marrone et al. (2011, Comput. Methods Appl. Mech. Engrg. 200, 1526-1542),
# the experiment of Buchner (2002, PhD thesis, TU Delft).  A water column
# H = 0.6 m high and 2H wide at the left end of a tank 5.366 H long;
# rho0 = 1000 kg/m^3, c0 = 40 sqrt(g H), Tait gamma = 7, particle spacing H/40.
# c0 = 40 sqrt(g H) keeps the density within 1.4 % of rho0 and every fluid
# particle out of the walls; at 20 sqrt(g H) (half the steps) the plunging wave
# reaches 3.9 % and a film falling down the right wall is drawn into it from
# t sqrt(g/H) = 6.2 on (TrixiParticles' set-up notes: Marrone et al. used 40
# for their weakly compressible runs and found 20 similar).
# Wendland C2 with h = 2 dx (TrixiParticles' 1.75 dx, at c0 = 20 sqrt(g H): noise 0.056 against 0.041
# here, and 0.038 against 0.026 from De Courcy et al.'s converged curve, at 10 %
# more cost).  The walls are four layers of boundary particles (the support,
# 2h = 4 dx, reaches four spacings), 4 m tall (the run-up jet reaches the top
# of a 2.4 m wall and falls over it), free slip (the artificial viscosity
# damps the approach along the wall's normal only, and a wall never pulls),
# their pressure extrapolated from the fluid (Adami et al. 2012).  Delta-SPH with the renormalised density
# gradient (Antuono et al. 2010, delta = 0.1) and artificial viscosity
# alpha = 0.02, both as in Marrone et al.
#
# The sensor P1 is on the right wall, centred 0.16 m above the floor, 9 mm
# tall: the probe averages a Shepard interpolation of the fluid over it, at
# the points whose kernel sum is at least 0.25 (wet: half of a wet wall face).
# Reference data and its provenance: ../shared/reference/dam_break_marrone2011
# (a copy, with De Courcy et al. 2024, in sphrun/reference/).  Time is t sqrt(g/H),
# pressure p / (rho0 g H).  What to look at: the first impact near 2.8, the
# plateau near 0.55 and the second impact near 5.8 against the experiment, and
# the slow rise (0.17 at 3, 0.45 at 5) of De Courcy et al.'s (2024) converged
# simulation at the same height, which misses the experiment by 0.23 itself.
name: dam_break_pressure
description: "2D dam break (Marrone et al. 2011), wall pressure P1 against Buchner 2002"
dimension: 2
domain: {lo: [-0.1, -0.1], hi: [3.33, 4.2]}
particles:
  spacing: 0.015                       # H / 40
  blocks:
    - {kind: lattice, lo: [0.0, 0.0], hi: [1.2, 0.6], hydrostatic: true}
    - {kind: lattice, lo: [-0.06, -0.06], hi: [3.2796, 0.0], boundary: true}   # floor
    - {kind: lattice, lo: [-0.06, 0.0], hi: [0.0, 4.0], boundary: true}        # left wall
    - {kind: lattice, lo: [3.2196, 0.0], hi: [3.2796, 4.0], boundary: true}    # right wall, x = 5.366 H
kernel: {kind: wendland_c2, hdx: 2.0}
material:
  rho0: 1000.0
  eos: {kind: tait, c0: 97.04, gamma: 7.0}  # 40 sqrt(g H)
physics:
  gravity: [0.0, -9.81]
  artificial_viscosity: {alpha: 0.02, beta: 0.0}
  density_diffusion: {kind: antuono, delta: 0.1}
  wall_slip: free_slip
probes:
  - {name: P1, quantity: pressure, at: [3.2196, 0.16], span: [0.0, 0.009], points: 3, every: 0.001, wet: 0.25}
checks: {warn: [wall]}                  # a particle inside a wall is counted and named, and fails the case
time: {end: 1.7311}                     # t sqrt(g/H) = 7
output: {frames: 70}
