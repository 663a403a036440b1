# Flat ground; the robot starts at the origin facing +x and walks to the goal.
format: 1
type: flat
ground:
  friction: 0.8
goal:
  distance: 1.0             # walk this far along +x [m]
  tolerance: 0.10           # the goal region's radius [m]
