# An uneven ladder in front of the robot (which starts at the origin, facing +x).
format: 1
type: ladder
ladder:
  rungs: 8                  # number of rungs (a climb of k rungs needs rungs k+1, k+2 above for the hands)
  spacing: 0.30             # nominal vertical distance between rungs [m]
  first_height: 0.30        # nominal height of the first rung above the ground [m]
  inclination_deg: 75.0     # angle of the rails from the ground (90 = vertical) [deg]
  rung_radius: 0.02         # [m]
  width: 0.60               # rung length between the rails [m]
  distance: 0.35            # horizontal distance from the origin to the ladder's foot [m]
  uneven: 0.05              # per-rung height offsets drawn uniformly in [-uneven, uneven] [m] from the seed
  friction: 0.8
ground:
  friction: 0.8
goal:
  climb_rungs: 4            # the goal stance: both feet this many rungs up
