# A step up a flight (after paper Fig. 7): the right foot swings from the tread below the left
# (stance) foot to the tread above it, a riser below and half a stride behind to a riser above and half a
# stride ahead: the periodic step of a climb of the stairs, one tread per step. Instantaneous posture
# optimization at each of the 70 via points.
format: 1
name: stair_up_right
kind: walking
parameters:
  side: right              # the swing foot
  stride: 0.6              # from 0.3 m behind the stance foot to 0.3 m ahead: two runs of 0.3 m (the stairs family's 0.25-0.35 m)
  rise: 0.14               # the end a riser of 0.14 m above the stance foot, the start one below (the family's 0.10-0.18 m)
  step_height: 0.05        # lift above the path from the start's height to the end's [m]: the warp onto a longer run or another riser keeps 2 cm from the treads
  crouch: 0.03             # the CoM 3 cm below the half-sitting height over the lower foot: the rear foot, a riser down and a stride behind, is out of reach of a higher CoM
  com_reach: 0.03          # the CoM within 3 cm of the stance foot's centre along x through single support: the quintic over the step would leave the sole, and the timing needs room for the CoP
  double_support: 0.25
  single_support: 0.8
  via_points: 70
  com_shift: 1.0
  foot_y: 0.09             # where the planner puts the feet (PlannerOptions.foot_y)
  min_knee_deg: 15
  max_change: 0.02
objective:
  torque_vars: [com_z]     # static tau^T tau (eq. 10)
  momentum_vars: [body_pitch, waist_yaw, right_shoulder_pitch, right_elbow, left_shoulder_pitch, left_elbow]  # L^T L (eq. 11)
  bounds:
    com_z: [-0.04, 0.08]   # the torque solve stands the CoM up to 8 cm above its crouched nominal where the legs reach
    body_pitch: [-0.15, 0.15]   # within the planner's 10 deg base tilt (0.2 rad: 11.5 deg, a warped step up was refused at 10.2 deg)
  regularization: 30
