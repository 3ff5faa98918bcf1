# Cost scaling: time per particle-step from ~10^2 to 10^6 particles in 2D and
# to 10^5 in 3D (block_2d.yaml, block_3d.yaml), 20 steps each, 2 repeats for
# the timing spread.  `sphrun report results/sweeps/cost_scaling` plots
# sweep_cost.png.  The largest 2D run holds ~10^6 particles (~0.5 GB).
name: cost_scaling
description: "Engine cost per particle-step vs particle count, 2D and 3D blocks at rest"
base: block_2d.yaml
points:
  - {base: block_2d.yaml, particles.spacing: 0.1}
  - {base: block_2d.yaml, particles.spacing: 0.03162}
  - {base: block_2d.yaml, particles.spacing: 0.01}
  - {base: block_2d.yaml, particles.spacing: 0.003162}
  - {base: block_2d.yaml, particles.spacing: 0.001}
  - {base: block_3d.yaml, particles.spacing: 0.2}
  - {base: block_3d.yaml, particles.spacing: 0.1}
  - {base: block_3d.yaml, particles.spacing: 0.04642}
  - {base: block_3d.yaml, particles.spacing: 0.02154}
max_steps: 20
repeat: 2
