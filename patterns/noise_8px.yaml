# noise_8px: uniform random value per 8x8 block
generator: noise
seed: 108
group: texture
description: uniform random value per 8x8 block
params:
  grain_px: 8
