# Every GoogleTest suite, one folder per area, discovered by CTest.
# Tests read the real KITTI fixture from ../shared/fixtures/kitti (GALIMO_FIXTURES_DIR).

add_subdirectory(architecture)
add_subdirectory(common)
add_subdirectory(ga)
add_subdirectory(service)
add_subdirectory(synth)
add_subdirectory(frontend)
add_subdirectory(backend)
add_subdirectory(multihost)
add_subdirectory(report)
add_subdirectory(browser)
add_subdirectory(slurm)
