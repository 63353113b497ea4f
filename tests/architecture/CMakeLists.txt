# The include direction of the tree (docs/design.md, "Layers") against the CMake targets.
galimo_add_test(architecture_test
  SOURCES architecture_test.cpp architecture_check.cpp
  LABELS architecture)
