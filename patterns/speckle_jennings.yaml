# The study's elliptical speckle: Jennings & Black, "Texture-Based Photogrammetry Accuracy on
# Curved Surfaces", AIAA J. 2012, section III.D (seed 003). Lengths are in units of the
# baseline length L = sqrt(area / number of speckles); the study gives no pixel value for L.
generator: speckle
seed: 3652
group: texture
description: "the study's elliptical speckle (Jennings & Black 2012): L = 8 px, density 1, radii [0.25, 0.80] x [0.51, 1.13] L, intensity [0.3, 0.5], inverted"
params:
  baseline_px: 8.0             # L in projector pixels: 12288 speckles on 1024 x 768
  density: 1.0                 # speckles per L^2 (the definition of L)
  size: 1.0                    # radius multiplier
  radius_x: [0.25, 0.80]       # "local x radius across [0.25, 0.80]"
  radius_y: [0.51, 1.13]       # "local y radius was distributed across [0.51, 1.13]"
  radius_distribution: square  # "radii [...] distributed uniformly in the square"
  rotation_deg: [0.0, 180.0]   # "rotated by an angle of range [0, pi]"
  intensity: [0.3, 0.5]        # "given an intensity of [0.3, 0.5]"; overlaps add
  invert: true                 # "inverted (negated) to give a white background"
  offset: 1.0                  # raised by 1 before clipping to [0, 1] (the text says two: see README)
  supersample: 1               # pixel-centre sampling
