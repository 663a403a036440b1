# A turning step on flat ground (after paper Fig. 7): the left foot swings forward while the body
# turns clockwise (right), the foot from yawed 0.4 rad from the right (stance) foot to -0.4 rad
# (each foot turns 0.8 rad per step of its own, the body 0.4 rad per step). Instantaneous posture
# optimization at each of the 70 via points.
format: 1
name: walk_turn_cw_left
kind: walking
parameters:
  side: left
  stride: 0.3              # [m]
  turn: -0.4                # the end's yaw from the stance foot [rad]
  step_height: 0.03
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
    com_z: [-0.02, 0.03]
  regularization: 30
