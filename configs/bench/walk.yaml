# Walks to a pose: a goal position within 3 m, any heading, about half of them with boxes in the way.
format: 1
name: walk
description: 20 seeded walks to a pose (x 0.5-3 m, y -3 to 3 m, any yaw), random boxes on about half
terrain: walk-open
seeds: 20
family:
  x: [0.5, 3.0]
  y: [-3.0, 3.0]
  yaw: [-3.14, 3.14]
  random_obstacles: [0, 1]
samplers: [primitive, interpolated, uniform]
time_limit: 10.0
total_time: 120.0
max_samples: 2000
validate: true
