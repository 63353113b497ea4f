galimo_add_library(galimo_realism
  SOURCES realism_stats.cpp
  DEPS galimo_common opencv_core opencv_imgproc)
