galimo_add_library(galimo_metrics SOURCES odometry_metrics.cpp DEPS galimo_common Eigen3::Eigen)
