# Flat-ground walks of 0.5-4 m, every Plan validated in MuJoCo physics.
format: 1
name: flat
description: 20 seeded flat courses, goal distance 0.5-4 m
terrain: flat
seeds: 20
family:
  distance: [0.5, 4.0]
samplers: [primitive, interpolated, uniform, fixed]
time_limit: 5.0
total_time: 60.0
max_samples: 3000
validate: true            # every Plan executed in MuJoCo (natmo.envs.validate) at its planned timing
