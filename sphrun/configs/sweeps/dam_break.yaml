# Dam break (configs/validation/dam_break.yaml): mean front error against
# Koshizuka & Oka (1996) for T <= 2.7 as resolution, smoothing length and
# precision vary, 2 x 3 x 2 runs.  The runs stop at T = 2.75 (t = 0.62 s),
# which is all the metric reads; 60 frames resolve the front's history.  The
# walls are 0.16 m (4 layers at dx = 0.04) thick so that the support 2h of
# every point stays inside them.
name: dam_break
description: "Dam break: spacing x h/dx x precision, front error vs cost"
base: ../validation/dam_break.yaml
grid:
  particles.spacing: [0.04, 0.02]
  kernel.hdx: [1.3, 1.6, 2.0]
  run.precision: [float64, float32]
set:
  time.end: 0.62
  output.frames: 60
  particles.blocks.1.lo: [-0.16, -0.16]
  particles.blocks.1.hi: [4.16, 0.0]
  particles.blocks.2.lo: [-0.16, 0.0]
  particles.blocks.3.hi: [4.16, 4.0]
metric: dam_break
