galimo_add_library(galimo_synth_io
  SOURCES synth_writer.cpp
  DEPS galimo_synth galimo_common galimo_kitti opencv_core opencv_imgproc opencv_imgcodecs)
