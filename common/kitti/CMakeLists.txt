galimo_add_library(galimo_kitti
  SOURCES kitti_dataset.cpp
  DEPS galimo_common Eigen3::Eigen opencv_core opencv_imgcodecs)
