# color_stripes_n63: colour-spectrum stripes, 64 vertical stripes of 16 px (n = 63)
generator: color_spectrum
seed: 0
group: texture
description: colour-spectrum stripes, 64 vertical stripes of 16 px (n = 63)
params:
  n: 63
  axis: col
