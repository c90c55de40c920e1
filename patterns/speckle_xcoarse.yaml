# speckle_xcoarse: the study's speckle at four times the scale (L = 32 px)
generator: speckle
seed: 3655
group: texture
description: the study's speckle at four times the scale (L = 32 px)
params:
  baseline_px: 32.0
