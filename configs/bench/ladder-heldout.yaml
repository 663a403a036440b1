# The `ladder-priors` suite on the next 20 seeds of the same family (20-39): ladders no setting of
# the planner or the primitives was tuned on, for checking a figure measured on `ladder-priors`.
format: 1
name: ladder-heldout
description: the ladder-priors suite on seeds 20-39 of its family (held out from tuning), the two priors, validated in MuJoCo
terrain: ladder
seeds: [20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39]
family:
  uneven: [0.0, 0.05]
  spacing: [0.25, 0.35]
  inclination_deg: [70.0, 90.0]
samplers: [primitive, interpolated]
time_limit: 10.0
total_time: 60.0
max_samples: 2000
validate: true             # every Plan executed in MuJoCo (natmo.envs.validate) at its planned timing
