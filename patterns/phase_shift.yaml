# phase_shift: 4-step phase shift, period 32 px, columns then rows
generator: phase_shift
group: structured_light
description: 4-step phase shift, period 32 px, columns then rows
params:
  steps: 4
  period_px: 32.0
  axis: both
