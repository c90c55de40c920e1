# speckle_binary: black elliptical dots on white (intensity 1): a binary speckle
generator: speckle
seed: 3662
group: texture
description: 'black elliptical dots on white (intensity 1): a binary speckle'
params:
  intensity: [1.0, 1.0]
