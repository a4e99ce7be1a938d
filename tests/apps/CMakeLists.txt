mocap_add_cli_test(cli SOURCES cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
mocap_add_cli_test(analysis_cli SOURCES analysis_cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
mocap_add_cli_test(segment_cli SOURCES segment_cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
mocap_add_cli_test(dtw_cli SOURCES dtw_cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
mocap_add_cli_test(simulate_cli SOURCES simulate_cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
mocap_add_cli_test(capture_cli SOURCES capture_cli_test.cc DEPS mocap::capture)
mocap_add_cli_test(calibrate_cli SOURCES calibrate_cli_test.cc DEPS mocap::calib nlohmann_json::nlohmann_json)
mocap_add_cli_test(calibrate_intrinsics_cli SOURCES calibrate_intrinsics_cli_test.cc
  DEPS mocap::calib nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs opencv_aruco)
mocap_add_cli_test(reconstruct_cli SOURCES reconstruct_cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
mocap_add_cli_test(overlay_cli SOURCES overlay_cli_test.cc DEPS mocap::core opencv_core opencv_imgcodecs)
if(TARGET mocap_testing_v4l2)
  # The mocap binary runs under the umockdev preload (LD_PRELOAD) on a testbed.
  mocap_add_cli_test(cameras_cli SOURCES cameras_cli_test.cc
    DEPS mocap_testing_v4l2 nlohmann_json::nlohmann_json LABELS umockdev)
  mocap_add_cli_test(capture_v4l2_cli SOURCES capture_v4l2_cli_test.cc
    DEPS mocap_testing_v4l2 mocap::calib mocap::capture nlohmann_json::nlohmann_json
      -Wl,--no-as-needed umockdev-preload -Wl,--as-needed LABELS umockdev)
  target_compile_definitions(apps_capture_v4l2_cli_test PRIVATE
    MOCAP_V4L2_MMAP_SHIM_PATH="$<TARGET_FILE:mocap_v4l2_mmap_shim>")
  add_dependencies(apps_capture_v4l2_cli_test mocap_v4l2_mmap_shim)
endif()
if(TARGET mocap_testing_ps3eye)
  mocap_add_cli_test(capture_ps3eye_cli SOURCES capture_ps3eye_cli_test.cc
    DEPS mocap_testing_ps3eye mocap::calib mocap::capture nlohmann_json::nlohmann_json
      -Wl,--no-as-needed umockdev-preload -Wl,--as-needed LABELS umockdev)
endif()
mocap_add_cli_test(reliability_cli SOURCES reliability_cli_test.cc DEPS mocap::core nlohmann_json::nlohmann_json)
