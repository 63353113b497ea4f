# worker/: the LIMO pipeline (frontend, backend), the evaluators and the worker service.

foreach(part frontend backend service)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
