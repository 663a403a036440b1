# Six-rung ladders climbed four rungs: the hands reach the ladder's top (its last rungs and the rails).
format: 1
name: ladder-6
description: 20 seeded 6-rung ladders (offsets up to +-5 cm, spacing 0.25-0.35 m, inclination 70-90 deg), 4 rungs climbed, ending standing
terrain: ladder
seeds: 20
family:
  rungs: [6, 6]
  uneven: [0.0, 0.05]
  spacing: [0.25, 0.35]
  inclination_deg: [70.0, 90.0]
samplers: [primitive, interpolated, uniform]
time_limit: 10.0
total_time: 120.0
max_samples: 2000
validate: true             # every Plan executed in MuJoCo (natmo.envs.validate) at its planned timing
