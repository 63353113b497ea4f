# synth/: generated KITTI-format sequences.
#   galimo_synth     pure: scene, ray caster, textures, world builders, trajectory, sensors
#   galimo_synth_io  glue (io/): writes a sequence in the KITTI layout (PNG, .bin, calib, times, poses)
# `galimo synth` and `galimo bench synth` are in cli/.

galimo_add_library(galimo_synth
  SOURCES scene.cpp bvh.cpp parallel_ray_grid.cpp road_network.cpp textures.cpp trajectory.cpp world.cpp world_ground.cpp world_builder.cpp
          camera_renderer.cpp camera_sensor.cpp lidar_scanner.cpp synth_sequence.cpp height_field.cpp
          occupancy_grid.cpp pose_motion.cpp route_layout.cpp
  DEPS galimo_common Eigen3::Eigen Threads::Threads)
# The ray caster is the hot loop of `galimo synth`: optimise it even in Debug builds, and let
# sqrt compile to one instruction (no errno; results are unchanged).
target_compile_options(galimo_synth PRIVATE -O3 -fno-math-errno)

add_subdirectory(io)
