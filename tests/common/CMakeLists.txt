galimo_add_test(params_test SOURCES params_test.cpp DEPS galimo_params)
galimo_add_test(options_test SOURCES options_test.cpp DEPS galimo_common)
galimo_add_test(kitti_dataset_test SOURCES kitti_dataset_test.cpp DEPS galimo_kitti galimo_common)
galimo_add_test(odometry_metrics_test SOURCES odometry_metrics_test.cpp DEPS galimo_metrics galimo_kitti galimo_common)
# Runs the real `galimo` executable (GALIMO_BINARY), so it must be built first.
galimo_add_test(metric_command_test SOURCES metric_command_test.cpp DEPS galimo_kitti nlohmann_json::nlohmann_json)
add_dependencies(metric_command_test galimo)
# `galimo bench scaling` with small sizes (what it reports, not how fast).
galimo_add_test(bench_scaling_test SOURCES bench_scaling_test.cpp DEPS nlohmann_json::nlohmann_json)
add_dependencies(bench_scaling_test galimo)
galimo_add_test(realism_stats_test SOURCES realism_stats_test.cpp DEPS galimo_realism galimo_common opencv_core opencv_imgcodecs)
# `galimo bench realism` on the real fixture, against itself and a small generated sequence.
galimo_add_test(bench_realism_test SOURCES bench_realism_test.cpp DEPS nlohmann_json::nlohmann_json)
add_dependencies(bench_realism_test galimo)
