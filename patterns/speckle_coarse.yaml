# speckle_coarse: the study's speckle at twice the scale (L = 16 px)
generator: speckle
seed: 3654
group: texture
description: the study's speckle at twice the scale (L = 16 px)
params:
  baseline_px: 16.0
