# Build helpers: one function to declare a module library, one for a test,
# one for a CLI test, one for a benchmark, one for a fuzz target; compiler
# flags for all targets.

set(MOCAP_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Wimplicit-fallthrough)
if(MOCAP_WERROR)
  list(APPEND MOCAP_WARNING_FLAGS -Werror)
endif()

# Bind every symbol at load time. Besides being the hardened default, it works
# around GNU ld 2.40 (Debian 12) emitting an R_X86_64_NONE entry in .rela.plt
# for executables linking Ceres and OpenCV's calib3d, which the loader's lazy
# binding rejects ("unexpected PLT reloc type 0x00").
add_link_options(-Wl,-z,now)

if(MOCAP_SANITIZE)
  add_compile_options(-fsanitize=${MOCAP_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${MOCAP_SANITIZE})
endif()
if(MOCAP_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MOCAP_FUZZERS needs clang (CXX=clang++-14)")
  endif()
  # Libraries get coverage instrumentation; only fuzz executables link libFuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# mocap_add_library(<module> [INTERFACE] SOURCES ... DEPS ... PRIVATE_DEPS ...)
# Declares mocap_<module>, aliased mocap::<module>, with public headers in
# <module>/include and private ones in <module>/src.
function(mocap_add_library module)
  cmake_parse_arguments(ARG "INTERFACE" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target mocap_${module})
  if(ARG_INTERFACE)
    add_library(${target} INTERFACE)
    target_link_libraries(${target} INTERFACE ${ARG_DEPS})
  else()
    add_library(${target} STATIC ${ARG_SOURCES})
    target_include_directories(${target}
      PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    target_compile_options(${target} PRIVATE ${MOCAP_WARNING_FLAGS})
  endif()
  add_library(mocap::${module} ALIAS ${target})
endfunction()

# mocap_add_test(<module> <name> SOURCES ... DEPS ... [LABELS ...])
# Builds <module>_<name>_test and registers it with ctest as <module>.<name>.
function(mocap_add_test module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  set(target ${module}_${name}_test)
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} mocap_testing
                        GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_options(${target} PRIVATE ${MOCAP_WARNING_FLAGS})
  add_test(NAME ${module}.${name} COMMAND ${target})
  set_tests_properties(${module}.${name} PROPERTIES
    ENVIRONMENT "MOCAP_SHARED_DIR=${MOCAP_SHARED_DIR}"
    LABELS "${module};${ARG_LABELS}")
endfunction()

# mocap_add_cli_test(<name> SOURCES ... DEPS ... [LABELS ...])
# A test of the `mocap` command line, apps_<name>_test (ctest apps.<name>): it
# runs the built binary through mocap_testing_cli, so it is built after it.
function(mocap_add_cli_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  mocap_add_test(apps ${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS} mocap_testing_cli
                 LABELS ${ARG_LABELS})
  add_dependencies(apps_${name}_test mocap)
endfunction()

# mocap_add_benchmark(<name> SOURCES ... DEPS ...)
function(mocap_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name}_benchmark ${ARG_SOURCES})
  target_link_libraries(${name}_benchmark PRIVATE ${ARG_DEPS}
                        benchmark::benchmark benchmark::benchmark_main)
  target_compile_options(${name}_benchmark PRIVATE ${MOCAP_WARNING_FLAGS})
endfunction()

# mocap_add_fuzzer(<name> SOURCES ... DEPS ...)
function(mocap_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name}_fuzzer ${ARG_SOURCES})
  target_link_libraries(${name}_fuzzer PRIVATE ${ARG_DEPS})
  target_compile_options(${name}_fuzzer PRIVATE ${MOCAP_WARNING_FLAGS})
  target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
endfunction()
