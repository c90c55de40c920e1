# color_spectrum: the benchmark's colour-spectrum textures: 10 column + 9 row images, n = 2^k - 1 stripes, G_MAX = 256
generator: color_spectrum
group: structured_light
description: 'the benchmark''s colour-spectrum textures: 10 column + 9 row images, n = 2^k - 1 stripes, G_MAX = 256'
params:
  axis: both
  g_max: 256
