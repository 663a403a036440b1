# Stepping stones over a pit: two rows of square stones (one for each foot) between a start and a
# goal platform.
# Each stone's size, the gaps and the heights are drawn from the seed within the ranges below.
format: 1
type: stones
stones:
  count: 6                  # stones per row
  size: [0.20, 0.35]        # side of a stone [m]
  gap: [0.0, 0.15]          # gap between consecutive stones of a row [m]
  height: [-0.05, 0.05]     # the stones' tops about the platforms' height [m]
  lateral: 0.03             # sideways jitter of a stone about its row [m]
  row_gap: 0.04             # the gap between the two rows' inner edges [m]
  depth: 0.3                # the pit's floor below the platforms [m]
  platform: 0.6             # length of the start and goal platforms [m]
  friction: 0.8
ground:
  friction: 0.8
goal:
  tolerance: 0.2
