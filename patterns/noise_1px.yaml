# noise_1px: uniform random value per projector pixel
generator: noise
seed: 101
group: texture
description: uniform random value per projector pixel
params:
  grain_px: 1
