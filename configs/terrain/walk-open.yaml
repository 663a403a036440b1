# Flat ground with no obstacle written down: a walk to a pose, the bench family's base (it draws the
# pose and the random boxes per seed).
format: 1
type: flat
ground:
  friction: 0.8
goal:
  x: 1.5                    # [m]
  y: 0.5                    # [m]
  yaw: 0.5                  # heading at the goal [rad]
  tolerance: 0.15           # the feet's midpoint within this of (x, y) [m]
  yaw_tolerance: 0.25       # [rad]
