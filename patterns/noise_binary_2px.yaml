# noise_binary_2px: black or white per 2x2 block
generator: noise
seed: 202
group: texture
description: black or white per 2x2 block
params:
  grain_px: 2
  distribution: binary
