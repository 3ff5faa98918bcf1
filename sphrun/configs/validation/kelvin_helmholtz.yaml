# Kelvin-Helmholtz instability, 2D, with the smooth initial state of McNally,
# Lyra & Passy (2012, ApJS 201, 18): two shear layers at y = 1/4 and 3/4 of a
# periodic unit box between a light stream (rho 1, u +0.5) and a heavy one
# (rho 2, u -0.5), each jump smoothed over a width L = 0.025 by exponentials,
# pressure 2.5 everywhere, gamma 5/3, and a single mode seeded in the vertical
# velocity, v_y = 0.01 sin(4 pi x).  Particles on a square lattice with masses
# rho dx^2 (PySPH's set-up of the same problem).
#
# Reference: the amplitude of the seeded mode over time (McNally et al. eq.
# 10-13), from a grid code run side by side on the same work (pyro2's
# fourth-order finite-volume solver at 256^2 cells, converged to 0.5 % against
# 128^2; benchmarks/kelvin_helmholtz_reference.py, the curves in
# sphrun/reference/).  What to look at: the mode growing from 0.01 after
# t ~ 0.5 as the grid code's does and the layers rolling up by t = 2.
#
# The scheme: Wendland C4 (h = 2.2 dx), the pressure-energy formulation
# (Saitoh & Makino 2013: the pressure summed from the neighbours' energies, so
# the density step across each layer carries no pressure blip, the "surface
# tension" that holds SPH shear layers apart), a Cullen & Dehnen (2010)
# viscosity switch, so that the shear itself is not damped (at a constant
# alpha = 1 the mode decays to 0.003 by t = 2), a weak Price (2008)
# conductivity, and a Courant number of 0.2 (at 0.25 the total energy drifts by
# 9.9e-5 of itself by t = 2, at 0.2 by 5.3e-5).  Measured here (mean relative
# error of the amplitude over t in [0, 2]): 0.094, 0.080 and 0.067 at 32^2,
# 64^2 and 128^2 particles, for 1.26 times the steps of Courant 0.25.  The
# density formulation (p = (gamma - 1) rho E) at Courant 0.25: 0.198, 0.159 and
# 0.094; at 64^2 with alpha_u 1 0.194, without conductivity 0.163, with grad-h
# terms 0.190, with the cubic spline at h = 1.3 dx 0.477.
name: kelvin_helmholtz
description: "2D Kelvin-Helmholtz (McNally et al. 2012 smooth set-up), mode growth against a grid code"
dimension: 2
domain: {lo: [0.0, 0.0], hi: [1.0, 1.0], periodic: [true, true]}
particles:
  spacing: 0.015625            # 64 x 64 particles
  blocks:
    - kind: lattice
      lo: [0.0, 0.0]
      hi: [1.0, 1.0]
      fields:
        density: >-
          where(abs(y - 0.5) > 0.25, 1.0 + 0.5 * exp((0.25 - abs(y - 0.5)) / 0.025),
          2.0 - 0.5 * exp((abs(y - 0.5) - 0.25) / 0.025))
        velocity:
          - >-
            where(abs(y - 0.5) > 0.25, 0.5 - 0.5 * exp((0.25 - abs(y - 0.5)) / 0.025),
            -0.5 + 0.5 * exp((abs(y - 0.5) - 0.25) / 0.025))
          - "0.01 * sin(4.0 * pi * x)"
        pressure: "2.5"
kernel: {kind: wendland_c4, hdx: 2.2}
material:
  rho0: 1.0
  eos: {kind: ideal_gas, gamma: 1.6666666666666667}
physics:
  density: summation
  energy_equation: true
  artificial_viscosity: {alpha: 1.0, beta: 2.0, switch: {kind: cullen_dehnen, alpha_min: 0.0}}
  formulation: pressure_energy
  artificial_conductivity: {alpha_u: 0.2, signal: pressure}
time: {end: 2.0, cfl: 0.2}
output: {frames: 40}
