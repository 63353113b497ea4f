# The seed paper's combined experiment on KITTI 01 + 04 (Table III), tested on 00: population 50, 50
# generations, linear ranking, uniform crossover, flip mutation 0.1, fitness 1 / mean error. Workers
# must offer the real KITTI odometry root as dataset `kitti` (label images in
# sequences/{00,01,04}/labels_0 are optional; without them shrubbery_weight has no effect):
#   galimo worker --coordinator tcp://HOST:5555 --dataset kitti=/data/kitti
# The paper's code optimised SE(3)-aligned APE RMSE (docs/design.md, "Metrics"); set `metric:
# ape_rmse` to reproduce that, or keep the KITTI devkit error the paper's text names.
name: paper-combined
dataset: kitti
sequences: ["01", "04"]
holdout: ["00"]
metric: kitti_t_err
fitness: inverse_mean_error
ga:
  population: 50
  generations: 50
  mode: generational
  selection_pressure: 1.5
  crossover_rate: 1.0
  mutation_rate: 0.1
  elitism: 1
  seed: 1
  decoding: scaled
  seeds: [stock]
evaluation:
  task_timeout_s: 3600
  max_attempts: 3
