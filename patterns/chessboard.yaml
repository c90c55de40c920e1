# chessboard: chessboard of 64-px squares (16 x 12 at 1024 x 768) for projector calibration
generator: chessboard
group: calibration
description: chessboard of 64-px squares (16 x 12 at 1024 x 768) for projector calibration
params:
  square_px: 64
  offset_px: [0, 0]
