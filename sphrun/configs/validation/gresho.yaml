# Gresho-Chan vortex, 2D (Gresho & Chan 1990; the set-up of Liska & Wendroff
# 2003 and Springel 2010): a steady vortex held by its pressure gradient.
#
# Density 1, gamma 5/3, periodic box [-0.5, 0.5]^2.  Azimuthal velocity
# v_phi = 5r (r < 0.2), 2 - 5r (0.2 <= r < 0.4), 0 beyond; pressure
# 5 + 12.5 r^2, 9 + 12.5 r^2 - 20 r + 4 ln(5r), 3 + 4 ln 2 in the same rings,
# so that dp/dr = rho v_phi^2 / r.  The exact solution is the start at every
# time.  What to look at: the azimuthal velocity against the exact profile at
# t = 1 (the inner ring has turned about 0.8 times), the mean |v_phi - v_exact|
# over the particles with r < 0.5, and its fall with resolution.  The scheme:
# Wendland C4 with about 113 neighbours (fewer leave more particle noise), and a
# Cullen & Dehnen (2010) viscosity switch, so that the shear of the vortex is
# not damped by the artificial viscosity.
name: gresho
description: "2D Gresho-Chan vortex, ideal gas gamma 5/3, periodic box, t = 1"
dimension: 2
domain: {lo: [-0.5, -0.5], hi: [0.5, 0.5], periodic: [true, true]}
particles:
  spacing: 0.02              # 50 x 50 particles
  blocks:
    - kind: lattice
      lo: [-0.5, -0.5]
      hi: [0.5, 0.5]
      density: 1.0
      fields:
        velocity:
          - "-y * where(x**2 + y**2 < 0.04, 5.0, where(x**2 + y**2 < 0.16, 2.0 / sqrt(x**2 + y**2) - 5.0, 0.0))"
          - "x * where(x**2 + y**2 < 0.04, 5.0, where(x**2 + y**2 < 0.16, 2.0 / sqrt(x**2 + y**2) - 5.0, 0.0))"
        pressure: >-
          where(x**2 + y**2 < 0.04, 5.0 + 12.5 * (x**2 + y**2),
          where(x**2 + y**2 < 0.16, 9.0 + 12.5 * (x**2 + y**2) - 20.0 * sqrt(x**2 + y**2)
          + 4.0 * log(5.0 * sqrt(x**2 + y**2)), 3.0 + 4.0 * log(2.0)))
kernel: {kind: wendland_c4, hdx: 3.0}   # about 113 neighbours; h fixed (the density stays within 2 %)
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.6666666666666667}
physics:
  density: summation
  energy_equation: true
  artificial_viscosity: {alpha: 1.0, beta: 2.0, switch: {kind: cullen_dehnen, alpha_min: 0.0}}
time: {end: 1.0, cfl: 0.25}
output: {frames: 10}
