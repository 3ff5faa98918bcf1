# 2D Sedov-Taylor blast (configs/validation/sedov_2d.yaml): the energy
# equation's form x smoothing length (lagged, or solved with the grad-h terms)
# x resolution, 2 x 2 x 2 runs: the shock radius's error against the wall time
# with its Pareto front (the peak density is in each row's details).
# `sphrun sweep configs/sweeps/sedov_2d_options.yaml`, then
# `sphrun report results/sweeps/sedov_2d_options`.
name: sedov_2d_options
description: "2D Sedov blast: energy form x grad-h x resolution, error vs cost"
base: ../validation/sedov_2d.yaml
grid:
  physics.energy_form: [symmetric, asymmetric]
  kernel.grad_h: [false, true]
  particles.spacing: [0.02, 0.01]
set: {output.frames: 2}
metric: sedov_2d
