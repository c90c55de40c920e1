# sine_col_16px: one vertical sinusoid of period 16 px: a repetitive texture
generator: phase_shift
seed: 0
group: texture
description: 'one vertical sinusoid of period 16 px: a repetitive texture'
params:
  steps: 1
  period_px: 16.0
  axis: col
