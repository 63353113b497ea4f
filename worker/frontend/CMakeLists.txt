# worker/frontend/: the parameter-independent half of LIMO, run once per sequence and cached.
#   galimo_frontend_core  pure: tracking, labels, LIDAR depth on cv::Mat + Eigen values
#   galimo_frontend       glue: the sequence runner (KITTI reader) and the cache file
#   galimo_frontend_cli   `galimo frontend` and `galimo bench frontend`

galimo_add_library(galimo_frontend_core
  SOURCES feature_tracker.cpp semantic_labels.cpp lidar_depth.cpp frontend_options.cpp
    frontend_pipeline.cpp frontend_stats.cpp
  DEPS Eigen3::Eigen opencv_core opencv_imgproc opencv_video)

galimo_add_library(galimo_frontend
  SOURCES frontend.cpp track_cache.cpp
  DEPS galimo_frontend_core galimo_kitti spdlog::spdlog)

galimo_add_cli_library(galimo_frontend_cli
  SOURCES frontend_command.cpp frontend_bench.cpp
  DEPS galimo_frontend galimo_cli_common CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(galimo_frontend_cli PRIVATE
  GALIMO_DEFAULT_BENCH_DATASET="${PROJECT_SOURCE_DIR}/../shared/fixtures/kitti/seq00_first5")
