# worker/service/: the worker process (glue): the DEALER socket thread, the evaluation thread, the
# datasets it offers, and the analytic evaluator (for testing and benchmarking the service). Plus
# the CLI library of `galimo worker`, whose source lives in worker/cli/.

galimo_add_library(galimo_worker_service
  SOURCES analytic_evaluator.cpp worker_dataset.cpp worker_service.cpp evaluator_factory.cpp
  DEPS galimo_wire galimo_params galimo_kitti galimo_limo_evaluator spdlog::spdlog cppzmq PkgConfig::ZMQ
       Threads::Threads)

galimo_add_cli_library(galimo_cli_worker
  SOURCES ../cli/worker_command.cpp
  DEPS galimo_worker_service galimo_cli_common CLI11::CLI11)
