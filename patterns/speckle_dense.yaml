# speckle_dense: twice as many speckles of the study's size (density 2 per L^2)
generator: speckle
seed: 3657
group: texture
description: twice as many speckles of the study's size (density 2 per L^2)
params:
  density: 2.0
