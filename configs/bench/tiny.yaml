# A tiny suite for tests and smoke runs: 2 seeds of a short flat walk.
format: 1
name: tiny
terrain: flat
seeds: 2
family:
  distance: [0.3, 0.4]
samplers: [primitive, uniform]
time_limit: 600.0          # far off: the sample budget binds, so rows do not depend on load
total_time: 3000.0
max_samples: 1500
validate: false
