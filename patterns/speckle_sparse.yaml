# speckle_sparse: half as many speckles of the study's size (density 0.5 per L^2)
generator: speckle
seed: 3656
group: texture
description: half as many speckles of the study's size (density 0.5 per L^2)
params:
  density: 0.5
