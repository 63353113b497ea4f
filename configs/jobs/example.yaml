# A galimo tuning job: every option, with its default and meaning.
# Submit with `galimo submit configs/jobs/example.yaml`; an invalid file is refused with the list
# of every problem (unknown keys included), and nothing of it is stored.

# Job name: [A-Za-z0-9_.-], at most 64 characters. Required.
name: seq04-seq01-generational

# The dataset name workers offer (`galimo worker --dataset kitti=/data/kitti`). Required. A job
# pins, when it starts, the evaluator's pipeline hash and each sequence's fingerprint and frame
# count of the first worker that holds all its sequences; workers whose data differ get none of
# its tasks (the coordinator logs why).
dataset: kitti

# Fitness sequences (KITTI names, at least one). Each chromosome is evaluated on each of them;
# tasks are dispatched longest sequence first.
sequences: ["04", "01"]

# Holdout sequences (optional, disjoint from `sequences`): never seen by the GA; at the end the
# best chromosome and the stock parameters are evaluated on them ("better than stock on unseen
# data?"). Default: none.
holdout: ["00"]

# The error per sequence: kitti_t_err (KITTI devkit translation error, %) or ape_rmse (APE RMSE
# after SE(3) alignment, metres: what the seed paper's code really optimised). Default kitti_t_err.
metric: ape_rmse

# Fitness of a chromosome from its per-sequence errors: inverse_mean_error = 1 / mean error (the
# seed code) or mean_inverse_error = mean of 1 / error (the paper's text). A failed sequence gives
# fitness 0. Default inverse_mean_error.
fitness: inverse_mean_error

ga:
  population: 50           # individuals per generation, [2, 100000]; default 50
  generations: 50          # generations including generation 0, [1, 100000]; default 50
  mode: generational       # generational | steady_state (the seed code's K pairs); default generational
  selection_pressure: 1.5  # SP of linear ranking selection, [1, 2]; default 1.5
  crossover_rate: 1.0      # probability a pair is recombined (uniform crossover), [0, 1]; default 1.0
  mutation_rate: 0.1       # flip probability per bit, [0, 1]; default 0.1
  elitism: 2               # best individuals carried unchanged (generational), [0, population); default 1
  pairs_per_iteration: 5   # K of steady_state mode, >= 1; default 5
  seed: 7                  # seed of the GA's generator: same seed, same history; default 1
  decoding: scaled         # scaled | reference (the seed paper's bit slices); default scaled
  # Seed chromosomes placed first in generation 0: `stock` (the chromosome nearest to the stock
  # 0.95/400/400/400/0.9, scaled decoding only) or 55 characters of 0/1. Default: none.
  seeds:
    - stock
    - "1111001100111001100011100110001110011000111001100011100"

evaluation:
  task_timeout_s: 1800     # lease of one task on a worker [s], (0, 1e6]; default 3600
  max_attempts: 3          # dispatches of a task before it is final as failed (fitness 0), [1, 100]; default 3

# What `galimo report` draws beyond the GA's history: extra evaluations, run and cached like any
# other task. Default: neither.
report:
  holdout_every: 1         # best chromosome so far on the holdout sequences every K generations
                           # (the overfitting curve); needs holdout sequences; [0, 1000]; 0 = off
  sensitivity_points: 11   # at the end, each parameter swept alone over this many values around
                           # the best and around stock; 0 or [3, 101]
