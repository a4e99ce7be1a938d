mocap_add_test(architecture module_includes SOURCES module_includes_test.cc DEPS mocap::core)
target_compile_definitions(architecture_module_includes_test PRIVATE
  MOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
