# The seed paper's combined experiment (Table III: population 50, 50 generations, linear ranking,
# uniform crossover, flip mutation 0.1, fitness 1 / mean error) on generated clones of KITTI's own
# drives: 01 + 04 tuned, 00 held out. Make the clones (docs/design.md, "Routes from real poses")
# from the real ground truth, then offer them to the workers as dataset `clones`:
#   for s in 00 01 04; do galimo synth --route kitti/poses/$s.txt --sequence $s --out data/clones; done
#   galimo worker --coordinator tcp://HOST:5555 --dataset clones=data/clones
name: clones-combined
dataset: clones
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
report:
  holdout_every: 10       # the best so far on the 00 clone every 10 generations
  sensitivity_points: 0
evaluation:
  task_timeout_s: 3600
  max_attempts: 3
