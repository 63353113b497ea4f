# Frontend tests: the pure stages on generated images and scans (fast), the cache file, and the
# whole frontend on the real KITTI fixture (seq00_first5) and through the `galimo` executable.

galimo_add_test(frontend_core_test
  SOURCES feature_tracker_test.cpp semantic_labels_test.cpp lidar_depth_test.cpp
  DEPS galimo_frontend galimo_common)

galimo_add_test(frontend_test
  SOURCES track_cache_test.cpp frontend_kitti_test.cpp frontend_cli_test.cpp frontend_synth_test.cpp
  DEPS galimo_limo galimo_frontend galimo_common nlohmann_json::nlohmann_json)
# frontend_cli_test and frontend_synth_test run the `galimo` executable.
add_dependencies(frontend_test galimo)
