# Flights of stairs up to a landing; about half of them with a handrail on the left.
format: 1
name: stairs
description: 20 seeded flights (rise 0.10-0.18 m, run 0.25-0.35 m, 3-8 treads, a handrail on half), up to the landing
terrain: stairs
seeds: 20
family:
  count: [3, 8]
  rise: [0.10, 0.18]
  run: [0.25, 0.35]
  handrails: [0, 1]
samplers: [primitive, interpolated, uniform]
time_limit: 10.0
total_time: 120.0
max_samples: 2000
validate: true
