# common/: what every process shares. Pure libraries (params, metrics) know only Eigen and plain
# types; the KITTI reader and the CLI helpers are glue around them.

galimo_add_library(galimo_params SOURCES params/limo_params.cpp)

galimo_add_library(galimo_metrics
  SOURCES metrics/odometry_metrics.cpp
  DEPS Eigen3::Eigen)

galimo_add_library(galimo_kitti
  SOURCES kitti/kitti_dataset.cpp
  DEPS Eigen3::Eigen opencv_core opencv_imgcodecs)

galimo_add_cli_library(galimo_cli_common
  SOURCES cli/cli.cpp cli/params_command.cpp cli/metric_command.cpp cli/metric_bench.cpp
  DEPS galimo_params galimo_metrics galimo_kitti CLI11::CLI11 nlohmann_json::nlohmann_json)

add_subdirectory(synth)
