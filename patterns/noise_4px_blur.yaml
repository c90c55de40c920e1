# noise_4px_blur: 4x4 block noise blurred (sigma 1.5 px), stretched to [0, 1]
generator: noise
seed: 304
group: texture
description: 4x4 block noise blurred (sigma 1.5 px), stretched to [0, 1]
params:
  grain_px: 4
  blur_px: 1.5
  stretch: true
