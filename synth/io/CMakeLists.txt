galimo_add_library(galimo_synth_io
  SOURCES synth_writer.cpp png_file.cpp
  DEPS galimo_synth galimo_common galimo_kitti opencv_core opencv_imgproc PNG::PNG ZLIB::ZLIB)
