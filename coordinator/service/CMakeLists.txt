# coordinator/service/: the coordinator process (glue around the pure GA): job files, the SQLite
# state store, the ZeroMQ event loop. `galimo coordinator` and the control commands are in cli/.

galimo_add_library(galimo_coordinator
  SOURCES fitness.cpp job_spec.cpp state_store.cpp job.cpp coordinator.cpp coordinator_jobs.cpp
          coordinator_reports.cpp coordinator_report_data.cpp coordinator_workers.cpp zap_authenticator.cpp
  DEPS galimo_ga galimo_wire galimo_proto galimo_common galimo_params galimo_evaluation
       SQLite::SQLite3 yaml-cpp spdlog::spdlog cppzmq PkgConfig::ZMQ nlohmann_json::nlohmann_json
       Threads::Threads)
