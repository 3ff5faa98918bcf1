# Equal-mass Sod (configs/validation/sod_equal_mass.yaml): the gas terms on and
# off, artificial conductivity (none, Price's pressure signal, the sound-speed
# signal) x viscosity switch (none, Morris & Monaghan, Cullen & Dehnen) x kernel
# and smoothing length (cubic spline, h lagged from the last step at hdx 2, as
# the shipped sod case; cubic spline at hdx 1.2 or 1 or quintic spline with h
# solved with the density and the grad-h terms) x resolution, 3 x 3 x 4 x 2 runs:
# the L1 density error against the wall time with its Pareto front.
# `sphrun sweep configs/sweeps/sod_gas_options.yaml`, then
# `sphrun report results/sweeps/sod_gas_options`.
name: sod_gas_options
description: "Equal-mass Sod: conductivity x viscosity switch x kernel/grad-h x resolution, error vs cost"
base: ../validation/sod_equal_mass.yaml
grid:
  physics.artificial_conductivity: [null, {alpha_u: 1.0}, {alpha_u: 0.2, signal: sound}]
  physics.artificial_viscosity.switch: [null, {alpha_min: 0.1}, {kind: cullen_dehnen, alpha_min: 0.1}]
  kernel:
    - {kind: cubic_spline, hdx: 2.0, adaptive: true}
    - {kind: cubic_spline, hdx: 1.2, adaptive: true, grad_h: true}
    - {kind: cubic_spline, hdx: 1.0, adaptive: true, grad_h: true}
    - {kind: quintic_spline, hdx: 1.8, adaptive: true, grad_h: true}
  particles.spacing: [0.0025, 0.00125]
set: {output.frames: 2}
metric: sod_equal_mass
