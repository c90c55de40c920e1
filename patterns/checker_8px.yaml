# checker_8px: chessboard of 8-px squares: a regular texture
generator: chessboard
seed: 0
group: texture
description: 'chessboard of 8-px squares: a regular texture'
params:
  square_px: 8
