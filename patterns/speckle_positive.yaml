# speckle_positive: the study's speckle not inverted: black background, brighter where speckles overlap
generator: speckle
seed: 3660
group: texture
description: 'the study''s speckle not inverted: black background, brighter where speckles overlap'
params:
  invert: false
