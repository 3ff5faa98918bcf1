# Dam break with wall pressure (configs/validation/dam_break_pressure.yaml):
# mean error of the pressure P1 against De Courcy et al.'s (2024) converged
# simulation at the sensor's height (the validation case's mae_peer; against
# Buchner's experiment even that simulation is 0.23 off) as density
# diffusion (off and each kind) and resolution (H/20, H/40) vary, 4 x 2 runs,
# for the speed/accuracy trade and its Pareto front (`sphrun report`).  The
# walls are 0.12 m thick here, so that at H/20 (dx = 0.03) they still hold the
# whole Wendland support 2h = 4 dx.
name: dam_break_pressure
description: "Dam break P1: density diffusion x resolution, error vs cost"
base: ../validation/dam_break_pressure.yaml
grid:
  physics.density_diffusion: [null, {kind: molteni}, {kind: antuono}, {kind: fourtakas}]
  particles.spacing: [0.03, 0.015]
set:
  output.frames: 14
  particles.blocks.1.lo: [-0.12, -0.12]
  particles.blocks.1.hi: [3.3396, 0.0]
  particles.blocks.2.lo: [-0.12, 0.0]
  particles.blocks.3.hi: [3.3396, 4.0]
  domain.lo: [-0.16, -0.16]
  domain.hi: [3.38, 4.2]
metric: sphrun.validation:dam_pressure_peer
