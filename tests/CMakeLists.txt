# Every GoogleTest suite, one folder per area, discovered by CTest.
# Tests read the real KITTI fixture from ../shared/fixtures/kitti (GALIMO_FIXTURES_DIR).

foreach(area common ga service synth frontend backend)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
