# Flat ground: walk to a pose (position and heading) around a box in the way.
format: 1
type: flat
ground:
  friction: 0.8
goal:
  x: 2.0                    # [m]
  y: 1.0                    # [m]
  yaw: 1.57                 # heading at the goal [rad]
  tolerance: 0.15           # the feet's midpoint within this of (x, y) [m]
  yaw_tolerance: 0.25       # [rad]
obstacles:
  - {name: box, center: [1.0, 0.45], size: [0.4, 0.4, 0.8]}   # centre [x, y] on the ground, size [m]
