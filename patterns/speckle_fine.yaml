# speckle_fine: the study's speckle at half the scale (L = 4 px)
generator: speckle
seed: 3653
group: texture
description: the study's speckle at half the scale (L = 4 px)
params:
  baseline_px: 4.0
