# Tests of the generated KITTI-format sequences (common/synth), label "synth". Short sequences, < 60 s in all.
galimo_add_test(synth_geometry_test SOURCES synth_geometry_test.cpp DEPS galimo_synth galimo_common LABELS synth)
galimo_add_test(camera_sensor_test SOURCES camera_sensor_test.cpp DEPS galimo_synth LABELS synth)
galimo_add_test(synth_sensor_test SOURCES synth_sensor_test.cpp DEPS galimo_synth_io galimo_synth LABELS synth)
galimo_add_test(synth_io_test SOURCES synth_io_test.cpp DEPS galimo_synth_io galimo_kitti LABELS synth)
galimo_add_test(synth_route_test SOURCES synth_route_test.cpp DEPS galimo_synth_io galimo_synth galimo_kitti LABELS synth)
add_dependencies(synth_route_test galimo)
