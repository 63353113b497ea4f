# coordinator/service/: the coordinator process (glue around the pure GA): job files, the SQLite
# state store, the ZeroMQ event loop. Plus the CLI library of the service's subcommands, whose
# sources live in coordinator/cli/ (coordinator, submit, status, results, cancel, resume, workers,
# bench service).

galimo_add_library(galimo_coordinator
  SOURCES fitness.cpp job_spec.cpp state_store.cpp job.cpp coordinator.cpp coordinator_jobs.cpp
          coordinator_reports.cpp
  DEPS galimo_ga galimo_wire galimo_params SQLite::SQLite3 yaml-cpp spdlog::spdlog cppzmq
       PkgConfig::ZMQ nlohmann_json::nlohmann_json Threads::Threads)

galimo_add_cli_library(galimo_cli_service
  SOURCES ../cli/control_client.cpp ../cli/coordinator_command.cpp ../cli/control_commands.cpp
          ../cli/bench_service.cpp
  DEPS galimo_coordinator galimo_worker_service galimo_cli_common CLI11::CLI11
       nlohmann_json::nlohmann_json)
