# Ladder climbing (paper Fig. 8): the right foot moves up one rung while the other three contacts
# stay; L^T L minimized over (com_x, com_z, body pitch, waist pitch) under static equilibrium with
# friction at each contact. The four ladder_*_up primitives chain (left hand, right hand, left
# foot, right foot) into a climb of one rung.
format: 1
name: ladder_right_foot_up
kind: climbing
parameters:
  limb: right_foot
  terrain: ladder          # the shipped ladder, rungs made even
  foot_rung: 0             # feet start on this rung (0-based)
  hand_offset: 3           # hands start this many rungs above the feet
  grasp_pitch_deg: -60.0   # grasp frames pitched about the rung axis [deg]
  hand_width: 0.50         # [m]
  foot_width: 0.18         # [m]
  duration: 5.0            # [s]
  via_points: 30
objective:
  momentum_vars: [com_x, com_z, body_pitch, CHEST_JOINT1]
