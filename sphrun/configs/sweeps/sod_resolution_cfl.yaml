# Sod shock tube (configs/validation/sod.yaml): error against the exact Riemann
# solution as the particle spacing and the CFL number vary, 3 x 3 runs.
# `sphrun sweep configs/sweeps/sod_resolution_cfl.yaml`, then
# `sphrun report results/sweeps/sod_resolution_cfl --tolerance 0.05`:
# error vs wall time with its Pareto front, the convergence order in dx per
# CFL number, and the cheapest setting within the tolerance.
name: sod_resolution_cfl
description: "Sod shock tube: particle spacing x CFL number, error vs cost"
base: ../validation/sod.yaml
grid:
  particles.spacing: [0.005, 0.0025, 0.00125]
  time.cfl: [0.1, 0.25, 0.5]
set: {output.frames: 2}
metric: sod
repeat: 1
