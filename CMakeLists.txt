cmake_minimum_required(VERSION 3.22)
project(galimo VERSION 0.1.0 LANGUAGES CXX)

# Default to Release only when the user did not choose (never force it).
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(GALIMO_BUILD_TESTS "Build the GoogleTest suites under tests/" ON)
option(GALIMO_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video calib3d features2d)
# libpng (Debian libpng-dev): synth/io writes its PNGs with a chosen row filter.
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
# cpp-httplib (Debian libcpp-httplib-dev): the dashboard's HTTP server.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(cppzmq REQUIRED)
find_package(Protobuf REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
if(GALIMO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()

# One place for per-target compile settings (no global flags).
function(galimo_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(GALIMO_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# The architecture manifest: one line per galimo target (name | folder | files | galimo deps),
# written to the build tree for tests/architecture, which checks that every include follows the
# declared dependencies and the layers of docs/design.md.
function(galimo_record_target name folder files deps)
  set(galimo_deps "")
  foreach(dep IN LISTS deps)
    if(dep MATCHES "^galimo_")
      list(APPEND galimo_deps ${dep})
    endif()
  endforeach()
  file(RELATIVE_PATH rel_folder ${PROJECT_SOURCE_DIR} ${folder})
  list(REMOVE_ITEM files "")
  list(JOIN files "," files_text)
  list(JOIN galimo_deps "," deps_text)
  set_property(GLOBAL APPEND PROPERTY GALIMO_MANIFEST "${name}|${rel_folder}|${files_text}|${deps_text}")
endfunction()

# galimo_add_library(NAME [SOURCES a.cpp ...] [DEPS lib ...]): one target per folder of meaning.
# The folder's headers belong to it; a folder of headers only makes an INTERFACE library.
function(galimo_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  file(GLOB headers RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS *.hpp)
  if(ARG_SOURCES)
    add_library(${name} STATIC ${ARG_SOURCES} ${headers})
    target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${ARG_DEPS})
    galimo_target_defaults(${name})
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${ARG_DEPS})
    target_compile_features(${name} INTERFACE cxx_std_20)
  endif()
  galimo_record_target(${name} ${CMAKE_CURRENT_SOURCE_DIR} "${ARG_SOURCES};${headers}" "${ARG_DEPS}")
endfunction()

# galimo_add_test(NAME SOURCES a_test.cpp ... DEPS lib ...): one GoogleTest binary, discovered by CTest.
function(galimo_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    GALIMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GALIMO_BUILD_DIR="${PROJECT_BINARY_DIR}"
    GALIMO_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/../shared/fixtures"
    GALIMO_BINARY="$<TARGET_FILE:galimo>")
  galimo_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
  galimo_record_target(${name} ${CMAKE_CURRENT_SOURCE_DIR} "${ARG_SOURCES}" "${ARG_DEPS}")
endfunction()

# Lower layers first (docs/design.md): common <- proto <- coordinator, worker; synth -> common;
# cli -> all.
add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(synth)
add_subdirectory(coordinator)
add_subdirectory(worker)
add_subdirectory(cli)

if(GALIMO_BUILD_TESTS)
  add_subdirectory(tests)
endif()

get_property(galimo_manifest GLOBAL PROPERTY GALIMO_MANIFEST)
list(JOIN galimo_manifest "\n" galimo_manifest_text)
file(WRITE ${PROJECT_BINARY_DIR}/galimo_targets.txt "${galimo_manifest_text}\n")
