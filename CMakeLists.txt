cmake_minimum_required(VERSION 3.22)
project(mocap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(MOCAP_WERROR "Treat compiler warnings as errors" OFF)
set(MOCAP_SANITIZE "" CACHE STRING
    "Comma-separated sanitizers for every target, e.g. address,undefined")
option(MOCAP_TESTS "Build the GoogleTest suites" ON)
option(MOCAP_BENCHMARKS "Build the Google Benchmark executables" ON)
option(MOCAP_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
set(MOCAP_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH
    "The shared folder (STYLE.md, notes, real data) beside the project")

include(cmake/mocap.cmake)

# Third-party libraries, all from Debian packages (scripts/setup.sh).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d aruco)
find_package(Ceres REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)  # PS3 Eye driver

add_subdirectory(core)
add_subdirectory(calib)
add_subdirectory(capture)
add_subdirectory(reconstruct)
add_subdirectory(simulators)
add_subdirectory(apps)

if(MOCAP_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MOCAP_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()
if(MOCAP_FUZZERS)
  add_subdirectory(fuzz)
endif()
