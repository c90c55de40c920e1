# graycode: the benchmark's binary coded stripes: 10 column + 9 row Gray-code images (finest rows 2 px), then white and black
generator: graycode
group: structured_light
description: 'the benchmark''s binary coded stripes: 10 column + 9 row Gray-code images (finest rows 2 px), then white and black'
params:
  col_stripe_px: 1
  row_stripe_px: 2
  inverse: false
  references: true
