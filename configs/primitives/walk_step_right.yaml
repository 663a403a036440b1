# One flat-ground walking step (paper Fig. 7): the right foot swings forward by the stride while
# the other foot stands; instantaneous posture optimization at each of the 70 via points.
format: 1
name: walk_step_right
kind: walking
parameters:
  side: right              # the swing foot
  stride: 0.4              # how far the swing foot moves forward, from stride/2 behind to stride/2 ahead [m]: twice the planner's first stride candidate (PlannerOptions.stride 0.2: the rear foot lands 0.2 m ahead of the other)
  step_height: 0.03        # peak lift of the swing foot [m]: 1 cm above what the planner's swing clearance asks
  double_support: 0.25     # each double-support phase [s]
  single_support: 0.8      # single-support phase [s]
  via_points: 70
  com_shift: 1.0           # fraction of the way the CoM moves sideways over the stance foot
  com_reach: 0.05          # the CoM within 5 cm of the stance foot's centre along x through single support (the quintic over the step comes within 3 cm of the sole's edge: no room for the CoP when the step is timed)
  foot_y: 0.09             # each foot this far off the centre line [m]: where the planner puts them (PlannerOptions.foot_y)
  min_knee_deg: 15         # both knees bent >= 15 deg at every via point (the torque solve's admissible set): com_z rises for the torque, no leg stretched into its singularity
  max_change: 0.02         # an optimized coordinate moves <= 0.02 m or rad from one via point to the next: no IK-branch jumps, no arm flicking
objective:
  torque_vars: [com_z]     # static tau^T tau (eq. 10)
  momentum_vars: [body_pitch, waist_yaw, right_shoulder_pitch, right_elbow, left_shoulder_pitch, left_elbow]  # L^T L (eq. 11)
  bounds:                  # offsets from the nominal (half-sitting) values [m, rad]
    com_z: [-0.02, 0.03]   # the upper bound keeps the stance knee >= ~15 deg, off the straight-leg singularity
  regularization: 30
