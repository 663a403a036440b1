# Ladder climbing (paper Fig. 8), one move of the climb as natmo's sequence planner takes it:
# the left hand moves one rung up, to the right hand's rung.
# The free limb follows an arc that lifts it off its support, backs it away from the ladder and
# brings it in over its target; L^T L is minimized at each via point over (com_x, com_z, body
# pitch, waist pitch), near the nominal blend of the two stances, under static equilibrium with
# friction at every contact; every via point must pass the step planner's collision and
# swing-clearance test (a constraint).
format: 1
name: ladder_left_hand_up
kind: climbing
parameters:
  limb: left_hand
  terrain: ladder          # the shipped ladder, rungs made even
  start: {right_hand: 3, left_hand: 2, right_foot: 0, left_foot: 0}   # rung index or ground; a hand left out is free
  to: 3                    # the moving limb's target rung
  grasp_pitch_deg: -60.0   # grasp frames pitched about the rung axis [deg]
  hand_width: 0.50         # [m]
  foot_width: 0.18         # [m]
  duration: 5.0            # [s]
  via_points: 30
  hold_torque: false       # from its cheapest-to-hold ends the weight shift before it costs more than the stand-in between the same ends
objective:
  momentum_vars: [com_x, com_z, body_pitch, waist_pitch]
  # weight of |x - x_nominal|^2 [(kg m^2/s)^2 per unit^2]: L^T L trades evenly with staying near
  # the smooth nominal blend (an offset of ~5 cm costs ~1)
  regularization: 300.0
