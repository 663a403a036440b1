# Stepping stones over a pit (squares 0.20-0.35 m, gaps up to 0.15 m, heights +-5 cm, drawn per seed).
format: 1
name: stones
description: 20 seeded stepping-stone courses (two rows of 4-7 stones), from the start platform to the goal platform
terrain: stones
seeds: 20
family:
  count: [4, 7]
samplers: [primitive, interpolated, uniform]
time_limit: 10.0
total_time: 120.0
max_samples: 2000
validate: true
