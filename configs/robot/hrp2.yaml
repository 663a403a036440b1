# natmo robot description: an HRP-2-class humanoid (see tools/make_hrp2_mjcf.py for the sources
# of the model's numbers). Another humanoid is added by writing another file like this one and its
# MJCF model; no code changes.
format: 1
name: hrp2
model: hrp2.xml                # MJCF, relative to this file; loaded by Pinocchio AND MuJoCo

# Joint groups (names of 1-DOF joints in the MJCF). Used for joint travel per limb, coordinate
# choices and the planner's per-group sampling.
joint_groups:
  torso: [CHEST_JOINT0, CHEST_JOINT1]
  head: [HEAD_JOINT0, HEAD_JOINT1]
  right_arm: [RARM_JOINT0, RARM_JOINT1, RARM_JOINT2, RARM_JOINT3, RARM_JOINT4, RARM_JOINT5]
  left_arm: [LARM_JOINT0, LARM_JOINT1, LARM_JOINT2, LARM_JOINT3, LARM_JOINT4, LARM_JOINT5]
  right_gripper: [RARM_JOINT6]
  left_gripper: [LARM_JOINT6]
  right_leg: [RLEG_JOINT0, RLEG_JOINT1, RLEG_JOINT2, RLEG_JOINT3, RLEG_JOINT4, RLEG_JOINT5]
  left_leg: [LLEG_JOINT0, LLEG_JOINT1, LLEG_JOINT2, LLEG_JOINT3, LLEG_JOINT4, LLEG_JOINT5]

# Joint roles: code names a joint by its role (natmo.robot.roles), never by this robot's joint names.
joint_roles:
  waist_yaw: CHEST_JOINT0
  waist_pitch: CHEST_JOINT1
  head_yaw: HEAD_JOINT0
  head_pitch: HEAD_JOINT1
  right_shoulder_pitch: RARM_JOINT0
  left_shoulder_pitch: LARM_JOINT0
  right_elbow: RARM_JOINT3
  left_elbow: LARM_JOINT3
  right_knee: RLEG_JOINT3
  left_knee: LLEG_JOINT3

# Limits. Position ranges and torque limits live in the MJCF (range, actuatorfrcrange); MJCF has
# no velocity limit, so it is given here [rad/s], per group with a default.
velocity_limits:
  default: 3.0
  head: 2.0
  right_gripper: 2.0
  left_gripper: 2.0

# Contacts the robot can make. Feet are rectangles given by four corner sites in the sole plane
# (z = 0 of the sole frame, normal +z); the contact force is a point force per corner inside a
# friction pyramid. Hands grasp rungs: the grasp frame's y axis lies along the rung; a grasp can
# push and pull within the stated bounds on its wrench (in the grasp frame).
contacts:
  right_foot: {type: foot, frame: r_sole, corners: [r_sole_c0, r_sole_c1, r_sole_c2, r_sole_c3], friction: 0.8}
  left_foot: {type: foot, frame: l_sole, corners: [l_sole_c0, l_sole_c1, l_sole_c2, l_sole_c3], friction: 0.8}
  right_hand: {type: grasp, frame: r_grasp, force_limit: [400.0, 400.0, 400.0], moment_limit: [20.0, 5.0, 20.0]}
  left_hand: {type: grasp, frame: l_grasp, force_limit: [400.0, 400.0, 400.0], moment_limit: [20.0, 5.0, 20.0]}

# Named postures [deg]; joints not listed are 0. The base is placed so that the stance's soles
# lie flat on z = 0, centred about the origin.
postures:
  half_sitting:
    stance: [right_foot, left_foot]
    joints:
      RLEG_JOINT2: -26.0
      RLEG_JOINT3: 50.0
      RLEG_JOINT4: -24.0
      LLEG_JOINT2: -26.0
      LLEG_JOINT3: 50.0
      LLEG_JOINT4: -24.0
      CHEST_JOINT1: 0.0
      RARM_JOINT0: 15.0
      RARM_JOINT1: -10.0
      RARM_JOINT3: -30.0
      LARM_JOINT0: 15.0
      LARM_JOINT1: 10.0
      LARM_JOINT3: -30.0
