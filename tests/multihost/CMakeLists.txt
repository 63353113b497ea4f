# Multi-host tests: a coordinator and two workers, each in a network namespace of its own made by
# the test (NetnsLab), joined by veth pairs on 10.77.0.0/16, with links cut and the coordinator
# killed. Need root and `ip`; they skip with the reason anywhere else (label multihost).

galimo_add_test(multihost_test
  SOURCES multihost_test.cpp netns_lab.cpp
  DEPS galimo_wire nlohmann_json::nlohmann_json
  LABELS multihost)
# The test runs the `galimo` executable (GALIMO_BINARY) inside the namespaces.
add_dependencies(multihost_test galimo)
