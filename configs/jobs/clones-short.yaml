# A short version of clones-combined.yaml that ends in under 30 minutes on two workers of a 2-core
# machine: the same clones (01 + 04 tuned, all 4541 frames of the 00 clone held out), population 6,
# 3 generations; the 00 clone is evaluated once, for the best and for stock, at the end.
#   galimo worker --coordinator tcp://HOST:5555 --dataset clones=data/clones
name: clones-short
dataset: clones
sequences: ["01", "04"]
holdout: ["00"]
metric: kitti_t_err
fitness: inverse_mean_error
ga:
  population: 6
  generations: 3
  mode: generational
  selection_pressure: 1.5
  crossover_rate: 1.0
  mutation_rate: 0.1
  elitism: 1
  seed: 7
  decoding: scaled
  seeds: [stock]
report:
  holdout_every: 0
  sensitivity_points: 0
evaluation:
  task_timeout_s: 1800
  max_attempts: 3
