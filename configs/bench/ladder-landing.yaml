# Ladders onto a landing at their top (the rails running on above it), ending standing on it.
format: 1
name: ladder-landing
description: 20 seeded 4-rung ladders onto a landing (offsets up to +-5 cm, spacing 0.25-0.35 m, inclination 70-90 deg)
terrain: ladder-landing
seeds: 20
family:
  uneven: [0.0, 0.05]
  spacing: [0.25, 0.35]
  inclination_deg: [70.0, 90.0]
samplers: [primitive, interpolated, uniform]
time_limit: 10.0
total_time: 120.0
max_samples: 2000
validate: true
