# speckle_large_dots: the study's spacing with speckles 1.4 times as large
generator: speckle
seed: 3659
group: texture
description: the study's spacing with speckles 1.4 times as large
params:
  size: 1.4
