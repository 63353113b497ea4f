galimo_add_library(galimo_frontend
  SOURCES feature_tracker.cpp semantic_labels.cpp lidar_depth.cpp frontend_options.cpp
    frontend_pipeline.cpp frontend_stats.cpp
  DEPS galimo_common Eigen3::Eigen opencv_core opencv_imgproc opencv_video)
