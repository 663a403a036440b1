# A step onto the next tread (after paper Fig. 7): the right foot swings from beside the left
# (stance) foot, on its tread, to the tread above, a riser higher and a stride ahead (a step-to gait's
# first foot, or the first step onto a flight). Instantaneous posture optimization at each of the 70 via points.
format: 1
name: stair_onto_right
kind: walking
parameters:
  side: right
  stride: 0.3              # one run of the stairs family's 0.25-0.35 m [m]
  rise: 0.14               # the end a riser above the stance foot [m]
  start_rise: 0.0          # the start level with it
  step_height: 0.05        # lift above the path from the start's height to the end's [m]: the warp onto a longer run or another riser keeps 2 cm from the treads
  com_reach: 0.03          # the CoM within 3 cm of the stance foot's centre along x through single support (room for the CoP when the step is timed)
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
    com_z: [-0.04, 0.03]
    body_pitch: [-0.15, 0.15]   # within the planner's 10 deg base tilt (0.2 rad: 11.5 deg, a warped step up was refused at 10.2 deg)
  regularization: 30
