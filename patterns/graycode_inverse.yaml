# graycode_inverse: the 10 + 9 Gray-code images each followed by its inverse (OpenCV's order), then white and black
generator: graycode
group: structured_light
description: the 10 + 9 Gray-code images each followed by its inverse (OpenCV's order), then white and black
params:
  col_stripe_px: 1
  row_stripe_px: 2
  inverse: true
  references: true
