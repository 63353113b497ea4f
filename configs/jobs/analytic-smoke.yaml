# A small job for trying the service without KITTI data: run workers with the analytic evaluator
# (the closed-form test function) on a virtual dataset, e.g.
#   galimo coordinator --state-dir /tmp/galimo-state &
#   galimo worker --dataset kitti=virtual:04=271,01=1101,00=4541 --evaluator analytic:20 &
#   galimo submit configs/jobs/analytic-smoke.yaml && galimo status 1 --watch
# Every key is documented in example.yaml.
name: analytic-smoke
dataset: kitti
sequences: ["04", "01"]
holdout: ["00"]
metric: kitti_t_err
fitness: inverse_mean_error
ga:
  population: 12
  generations: 5
  seed: 11
  seeds: [stock]
evaluation:
  task_timeout_s: 60
  max_attempts: 3
