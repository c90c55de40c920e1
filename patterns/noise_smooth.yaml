# noise_smooth: per-pixel noise blurred (sigma 3 px), stretched to [0, 1]: smooth random texture
generator: noise
seed: 401
group: texture
description: 'per-pixel noise blurred (sigma 3 px), stretched to [0, 1]: smooth random texture'
params:
  grain_px: 1
  blur_px: 3.0
  stretch: true
