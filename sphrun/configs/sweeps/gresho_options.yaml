# Gresho-Chan vortex (configs/validation/gresho.yaml): the viscosity switch
# (constant alpha, Morris & Monaghan 1997, Cullen & Dehnen 2010) x neighbours
# (Wendland C4 at h = 2 dx and 3 dx: about 50 and 113) x resolution, 3 x 2 x 2
# runs: the mean |v_phi - v_exact| against the wall time with its Pareto front.
# `sphrun sweep configs/sweeps/gresho_options.yaml`, then
# `sphrun report results/sweeps/gresho_options`.
name: gresho_options
description: "Gresho vortex: viscosity switch x neighbours x resolution, error vs cost"
base: ../validation/gresho.yaml
grid:
  physics.artificial_viscosity.switch:
    - null
    - {kind: morris_monaghan, alpha_min: 0.0}
    - {kind: cullen_dehnen, alpha_min: 0.0}
  kernel.hdx: [2.0, 3.0]
  particles.spacing: [0.02, 0.01]
set: {output.frames: 2}
metric: gresho
