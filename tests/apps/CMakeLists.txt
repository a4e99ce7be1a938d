mocap_add_test(apps cli SOURCES cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
target_compile_definitions(apps_cli_test PRIVATE MOCAP_BINARY="$<TARGET_FILE:mocap>")
add_dependencies(apps_cli_test mocap)
