# noise_color_4px: independent R, G, B per 4x4 block
generator: noise
seed: 504
group: texture
description: independent R, G, B per 4x4 block
params:
  grain_px: 4
  channels: 3
