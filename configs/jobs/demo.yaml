# The demo job of deploy/demo.sh: a small GA seeded with the stock LIMO parameters, tuned on two
# generated sequences (urban "04" and highway "01", shaped like the paper's KITTI 04 and 01) and
# checked on a third it never sees (suburban "00"). Every option is explained in example.yaml.
name: demo
dataset: demo
sequences: ["04", "01"]
holdout: ["00"]
metric: kitti_t_err
fitness: inverse_mean_error
ga:
  population: 8
  generations: 4
  mode: generational
  selection_pressure: 1.5
  crossover_rate: 1.0
  mutation_rate: 0.1
  elitism: 1
  seed: 7
  decoding: scaled
  seeds: [stock]
report:
  holdout_every: 1        # the overfitting curve: the best so far on 00 after every generation
  sensitivity_points: 3   # each parameter alone at its minimum, middle and maximum
evaluation:
  task_timeout_s: 600
  max_attempts: 3
