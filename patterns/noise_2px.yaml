# noise_2px: uniform random value per 2x2 block
generator: noise
seed: 102
group: texture
description: uniform random value per 2x2 block
params:
  grain_px: 2
