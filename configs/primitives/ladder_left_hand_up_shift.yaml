# The weight shift before ladder_left_hand_up (the planner's remove step of that move), after the paper's
# eqs. 10-11: within the four-contact stance the move starts from, from where ladder_right_hand_up ends
# to where ladder_left_hand_up's primitive starts (balanced without the left hand, still held).
# Static tau^T tau over z_c (Table I ranks it first for the torque), then L^T L over body roll and
# pitch, waist pitch and body yaw near the smooth blend of the two ends; every via point must pass
# the step planner's validity test of that step (collisions, joint limits, base tilt, balance).
format: 1
name: ladder_left_hand_up_shift
kind: weight_shift
parameters:
  before: ladder_left_hand_up   # the move it prepares: its start stance and its primitive's first configuration
  after: ladder_right_hand_up    # the move before it, ending in that stance: where the shift starts
  duration: 2.0         # [s]
  via_points: 6         # both ends included (held there)
objective:
  torque_vars: [com_z]
  momentum_vars: [body_roll, body_pitch, waist_pitch, body_yaw]
  bounds:               # offsets from the blend at the shift's middle, scaled by sin(pi s) [m, rad]
    com_z: [-0.05, 0.08]
  regularization: 300.0
