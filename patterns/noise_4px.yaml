# noise_4px: uniform random value per 4x4 block
generator: noise
seed: 104
group: texture
description: uniform random value per 4x4 block
params:
  grain_px: 4
