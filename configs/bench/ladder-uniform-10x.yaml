# Uniform sampling with 10x the prior's budget (per step and per run) on the first 5 ladders of
# the `ladder` suite (same family, same seeds): does unbiased sampling get there given time?
format: 1
name: ladder-uniform-10x
description: uniform sampling with 10x the ladder suite's budgets (20000 samples and 100 s per step, 600 s per run), 5 of its ladders
terrain: ladder
seeds: 5
family:
  uneven: [0.0, 0.05]
  spacing: [0.25, 0.35]
  inclination_deg: [70.0, 90.0]
samplers: [uniform]
time_limit: 100.0
total_time: 600.0
max_samples: 20000
validate: false
