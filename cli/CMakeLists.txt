add_subdirectory(report)

# cli/: the one `galimo` executable (main.cpp), every subcommand and every `galimo bench`. Glue
# only: each command parses flags, validates options once, calls a library, prints the outcome.

galimo_add_library(galimo_cli
  SOURCES cli.cpp control_client.cpp params_command.cpp metric_command.cpp metric_bench.cpp
          synth_command.cpp frontend_command.cpp frontend_bench.cpp evaluate_command.cpp
          backend_bench.cpp coordinator_command.cpp control_commands.cpp keygen_command.cpp
          worker_command.cpp report_source.cpp report_command.cpp dashboard_command.cpp
          dashboard_page.cpp
          service_bench.cpp bench_cluster.cpp scaling_bench.cpp realism_bench.cpp
  DEPS galimo_common galimo_params galimo_metrics galimo_evaluation galimo_kitti galimo_realism galimo_proto
       galimo_wire galimo_synth galimo_synth_io galimo_coordinator galimo_frontend galimo_backend
       galimo_limo galimo_worker_service galimo_report PkgConfig::HTTPLIB CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog
       cppzmq PkgConfig::ZMQ)
# The real fixture beside the checkout, for the two benches that default to it: on their files
# only, so the other objects of galimo_cli do not depend on where the checkout lies (ccache).
set_source_files_properties(frontend_bench.cpp realism_bench.cpp PROPERTIES COMPILE_DEFINITIONS
  GALIMO_DEFAULT_BENCH_DATASET="${PROJECT_SOURCE_DIR}/../shared/fixtures/kitti/seq00_first5")

add_executable(galimo main.cpp)
# glog: Ceres logs through it; main() sets its level (Ceres brings the glog::glog target).
target_link_libraries(galimo PRIVATE galimo_cli CLI11::CLI11 glog::glog)
# Built at the top of the build tree, where the scripts and the README expect build/galimo.
set_target_properties(galimo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
galimo_target_defaults(galimo)
galimo_record_target(galimo ${CMAKE_CURRENT_SOURCE_DIR} "main.cpp" "galimo_cli")
