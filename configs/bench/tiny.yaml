# A tiny suite for tests and smoke runs: 2 seeds of a short flat walk.
format: 1
name: tiny
terrain: flat
seeds: 2
family:
  distance: [0.3, 0.4]
samplers: [primitive, uniform]
time_limit: 2.0
total_time: 20.0
validate: false
