# Tests mirror the modules: tests/<module>/<file>_test.cc, ctest name
# <module>.<file>. Shared helpers live in tests/testing.
add_library(mocap_testing STATIC testing/shared_data.cc testing/random_motion.cc
  testing/command.cc testing/marker_image.cc)
target_include_directories(mocap_testing PUBLIC testing/include)
target_link_libraries(mocap_testing PUBLIC mocap::core GTest::gtest)
target_compile_options(mocap_testing PRIVATE ${MOCAP_WARNING_FLAGS})

# Allocation counting: replaces the global operator new, so only the tests
# that count allocations link it (once per executable).
add_library(mocap_testing_allocations STATIC testing/allocation_counter.cc)
target_include_directories(mocap_testing_allocations PUBLIC testing/include)
target_compile_options(mocap_testing_allocations PRIVATE ${MOCAP_WARNING_FLAGS})

# Emulated devices for driver tests (umockdev; Debian umockdev, libumockdev-dev).
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
endif()
if(UMOCKDEV_FOUND)
  add_library(mocap_testing_umockdev STATIC testing/umockdev_handler_thread.cc)
  target_include_directories(mocap_testing_umockdev PUBLIC testing/include)
  target_link_libraries(mocap_testing_umockdev PUBLIC PkgConfig::UMOCKDEV)
  target_compile_options(mocap_testing_umockdev PRIVATE ${MOCAP_WARNING_FLAGS})
  add_library(mocap_testing_v4l2 STATIC testing/emulated_v4l2.cc)
  target_include_directories(mocap_testing_v4l2 PUBLIC testing/include)
  target_link_libraries(mocap_testing_v4l2 PUBLIC PkgConfig::UMOCKDEV PRIVATE mocap_testing_umockdev)
  target_compile_options(mocap_testing_v4l2 PRIVATE ${MOCAP_WARNING_FLAGS})
  add_library(mocap_testing_ps3eye STATIC testing/emulated_ps3eye.cc)
  target_include_directories(mocap_testing_ps3eye PUBLIC testing/include)
  target_link_libraries(mocap_testing_ps3eye PUBLIC PkgConfig::UMOCKDEV PRIVATE mocap::capture mocap_testing_umockdev)
  target_compile_options(mocap_testing_ps3eye PRIVATE ${MOCAP_WARNING_FLAGS})
  # Preload shim: MMAP of emulated V4L2 nodes (umockdev does not intercept mmap).
  add_library(mocap_v4l2_mmap_shim SHARED testing/v4l2_mmap_shim.cc)
  target_include_directories(mocap_v4l2_mmap_shim PUBLIC testing/include)
  # Never instrumented: it is preloaded into programs built without the
  # sanitizers (v4l2-ctl), which have no sanitizer runtime to resolve against.
  target_compile_options(mocap_v4l2_mmap_shim PRIVATE ${MOCAP_WARNING_FLAGS} -fno-sanitize=all)
  target_link_options(mocap_v4l2_mmap_shim PRIVATE -fno-sanitize=all)
else()
  message(STATUS "umockdev-1.0 not found: the emulated-device (umockdev) tests are skipped")
endif()

# CLI tests (mocap_add_cli_test): the path of the built `mocap` binary.
add_library(mocap_testing_cli STATIC testing/cli.cc)
target_include_directories(mocap_testing_cli PUBLIC testing/include)
target_link_libraries(mocap_testing_cli PUBLIC mocap_testing)
target_compile_definitions(mocap_testing_cli PRIVATE MOCAP_BINARY="$<TARGET_FILE:mocap>")
target_compile_options(mocap_testing_cli PRIVATE ${MOCAP_WARNING_FLAGS})

# The shared support's own checks.
mocap_add_test(testing matchers SOURCES testing/matchers_test.cc DEPS mocap_testing_allocations)

add_subdirectory(core)
add_subdirectory(calib)
add_subdirectory(simulators)
add_subdirectory(capture)
add_subdirectory(reconstruct)
add_subdirectory(architecture)
add_subdirectory(apps)
add_subdirectory(live)

# Simulated performer takes for reconstruction tests and benchmarks.
add_library(mocap_testing_scenes STATIC testing/performer_scene.cc testing/props_scene.cc)
target_include_directories(mocap_testing_scenes PUBLIC testing/include)
target_link_libraries(mocap_testing_scenes PUBLIC mocap::reconstruct mocap::simulators)
target_compile_options(mocap_testing_scenes PRIVATE ${MOCAP_WARNING_FLAGS})

# Exact comparison of marker trajectories (file round-trip tests).
add_library(mocap_testing_markers STATIC testing/marker_comparison.cc)
target_include_directories(mocap_testing_markers PUBLIC testing/include)
target_link_libraries(mocap_testing_markers PUBLIC mocap::reconstruct GTest::gtest)
target_compile_options(mocap_testing_markers PRIVATE ${MOCAP_WARNING_FLAGS})
