# speckle_small_dots: the study's spacing with speckles 0.7 times as large
generator: speckle
seed: 3658
group: texture
description: the study's spacing with speckles 0.7 times as large
params:
  size: 0.7
