# worker/service/: the worker process (glue): the DEALER socket thread, the evaluation thread, the
# datasets it offers, and the analytic evaluator (for testing and benchmarking the service).
# `galimo worker` is in cli/.

galimo_add_library(galimo_worker_service
  SOURCES analytic_evaluator.cpp worker_dataset.cpp worker_service.cpp evaluator_factory.cpp
  DEPS galimo_wire galimo_proto galimo_common galimo_params galimo_evaluation galimo_kitti
       galimo_limo spdlog::spdlog cppzmq PkgConfig::ZMQ Threads::Threads)
