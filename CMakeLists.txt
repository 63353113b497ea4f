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
find_package(PCL REQUIRED COMPONENTS common)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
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

# galimo_add_library(NAME SOURCES a.cpp ... DEPS lib ...)
function(galimo_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  galimo_target_defaults(${name})
endfunction()

# galimo_add_cli_library(NAME SOURCES ... DEPS ...): a library of `galimo` subcommands; the
# executable (defined below, after every folder) links all of them.
function(galimo_add_cli_library name)
  galimo_add_library(${name} ${ARGN})
  set_property(GLOBAL APPEND PROPERTY GALIMO_CLI_LIBRARIES ${name})
endfunction()

# galimo_add_test(NAME SOURCES a_test.cpp ... DEPS lib ...): one GoogleTest binary, discovered by CTest.
function(galimo_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    GALIMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GALIMO_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/../shared/fixtures"
    GALIMO_BINARY="$<TARGET_FILE:galimo>")
  galimo_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(coordinator)
add_subdirectory(worker)

# The one executable: coordinator/cli/main.cpp registers the subcommands of every folder.
get_property(galimo_cli_libraries GLOBAL PROPERTY GALIMO_CLI_LIBRARIES)
add_executable(galimo coordinator/cli/main.cpp)
# glog: Ceres logs through it; main() sets its level (Ceres brings the glog::glog target).
target_link_libraries(galimo PRIVATE ${galimo_cli_libraries} CLI11::CLI11 glog::glog)
galimo_target_defaults(galimo)

if(GALIMO_BUILD_TESTS)
  add_subdirectory(tests)
endif()
