# A flight of stairs up to a landing in front of the robot (which starts at the origin, facing +x),
# with a handrail on its left that the hands may use.
format: 1
type: stairs
stairs:
  count: 5                  # treads, the top one the landing
  rise: 0.14                # height of each step [m]
  run: 0.30                 # depth of each tread [m]
  width: 1.0                # [m]
  distance: 0.45            # x of the first step's front edge [m]
  landing: 1.2              # depth of the top landing [m]
  handrails: 1              # 0: none, 1: on the left, 2: both sides
  handrail_height: 0.9      # above the nosings [m]
ground:
  friction: 0.8
goal:
  tolerance: 0.2            # the feet's midpoint within this of the goal on the landing [m]
