# common/synth/: generated KITTI-format sequences.
#   galimo_synth        pure: scene, ray caster, textures, world builders, trajectory, sensors
#   galimo_synth_io     glue: writes a sequence in the KITTI layout (PNG, .bin, calib, times, poses)
#   galimo_cli_synth    `galimo synth` and `galimo bench synth`

galimo_add_library(galimo_synth
  SOURCES scene.cpp bvh.cpp road_network.cpp textures.cpp trajectory.cpp world.cpp world_ground.cpp world_builder.cpp
          camera_renderer.cpp lidar_scanner.cpp synth_sequence.cpp
  DEPS Eigen3::Eigen Threads::Threads)
# The ray caster is the hot loop of `galimo synth`: optimise it even in Debug builds, and let
# sqrt compile to one instruction (no errno; results are unchanged).
target_compile_options(galimo_synth PRIVATE -O3 -fno-math-errno)

galimo_add_library(galimo_synth_io
  SOURCES synth_writer.cpp
  DEPS galimo_synth galimo_kitti opencv_core opencv_imgproc opencv_imgcodecs)

galimo_add_cli_library(galimo_cli_synth
  SOURCES synth_command.cpp
  DEPS galimo_synth_io CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
