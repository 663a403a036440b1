# A step down a flight (after paper Fig. 7): the right foot swings from the tread above the left
# (stance) foot to the tread below it, a riser above and half a stride behind to a riser below and half a
# stride ahead: the periodic step of a descent, one tread per step. Instantaneous posture optimization
# at each of the 70 via points.
format: 1
name: stair_down_right
kind: walking
parameters:
  side: right              # the swing foot
  stride: 0.6              # two runs of 0.3 m [m]
  rise: -0.14              # the end a riser of 0.14 m below the stance foot, the start one above
  step_height: 0.05        # lift above the path from the start's height to the end's [m]: the warp onto a longer run or another riser keeps 2 cm from the treads
  crouch: 0.05             # the CoM 5 cm below the half-sitting height over the lower foot: the swing foot reaches a riser down and a stride ahead
  com_reach: 0.08          # the CoM within 8 cm of the stance foot's centre along x through single support (at 5 cm the swing leg cannot reach the tread below)
  double_support: 0.25
  single_support: 0.8
  via_points: 70
  com_shift: 1.0
  foot_y: 0.09
  min_knee_deg: 15
  max_change: 0.02
objective:
  torque_vars: [com_z]
  momentum_vars: [body_pitch, waist_yaw, right_shoulder_pitch, right_elbow, left_shoulder_pitch, left_elbow]
  bounds:
    com_z: [-0.04, 0.08]
    body_pitch: [-0.15, 0.15]   # within the planner's 10 deg base tilt (0.2 rad: 11.5 deg, a warped step up was refused at 10.2 deg)
  regularization: 30
