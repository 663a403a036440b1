# One flat-ground walking step (paper Fig. 7): the right foot swings forward by the stride while
# the other foot stands; instantaneous posture optimization at each of the 70 via points.
format: 1
name: walk_step_right
kind: walking
parameters:
  side: right              # the swing foot
  stride: 0.25             # how far the swing foot moves forward, from stride/2 behind to stride/2 ahead [m]
  step_height: 0.05        # peak lift of the swing foot [m]
  double_support: 0.25     # each double-support phase [s]
  single_support: 0.8      # single-support phase [s]
  via_points: 70
  com_shift: 1.0           # fraction of the way the CoM moves sideways over the stance foot
objective:
  torque_vars: [com_z]     # static tau^T tau (eq. 10)
  momentum_vars: [body_roll, body_pitch, waist_yaw, right_shoulder_pitch, right_elbow, left_shoulder_pitch, left_elbow]  # L^T L (eq. 11)
  bounds:                  # offsets from the nominal (half-sitting) values [m, rad]
    com_z: [-0.02, 0.03]   # the upper bound keeps the stance knee >= ~15 deg, off the straight-leg singularity
