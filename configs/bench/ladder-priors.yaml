# The `ladder` suite with its two priors only: the execution figure in half the runs of `natmo bench ladder`.
format: 1
name: ladder-priors
description: the ladder suite with its two priors only (the library primitive prior and the interpolated stand-in), 20 seeded uneven ladders, 4 rungs climbed, validated in MuJoCo
terrain: ladder
seeds: 20
family:
  uneven: [0.0, 0.05]
  spacing: [0.25, 0.35]
  inclination_deg: [70.0, 90.0]
samplers: [primitive, interpolated]
time_limit: 10.0
total_time: 60.0
max_samples: 2000
validate: true             # every Plan executed in MuJoCo (natmo.envs.validate) at its planned timing
