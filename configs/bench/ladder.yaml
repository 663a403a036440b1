# Uneven ladders: the primitive prior against uniform sampling and the fixed maneuvers, validated in MuJoCo.
format: 1
name: ladder
description: 20 seeded uneven ladders (offsets up to +-5 cm, spacing 0.25-0.35 m, inclination 70-90 deg), 4 rungs climbed
terrain: ladder
seeds: 20
family:
  uneven: [0.0, 0.05]
  spacing: [0.25, 0.35]
  inclination_deg: [70.0, 90.0]
samplers: [primitive, interpolated, uniform, fixed]
time_limit: 10.0
total_time: 60.0
max_samples: 2000
validate: true             # every Plan executed in MuJoCo (natmo.envs.validate) at its planned timing
