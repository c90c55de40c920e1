# noise_16px: uniform random value per 16x16 block
generator: noise
seed: 116
group: texture
description: uniform random value per 16x16 block
params:
  grain_px: 16
