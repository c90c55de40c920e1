# speckle_offset2: the paper's literal 'raised two units': white except where three or more speckles overlap
generator: speckle
seed: 3661
group: texture
description: 'the paper''s literal ''raised two units'': white except where three or more speckles overlap'
params:
  offset: 2.0
