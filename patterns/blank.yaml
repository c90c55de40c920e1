# blank: all white: the projector as a flood light
generator: uniform
description: 'all white: the projector as a flood light'
params:
  level: 1.0
