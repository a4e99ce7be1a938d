# apps: the `mocap` command line; argument parsing and wiring only.
add_subdirectory(live)

add_executable(mocap
  src/main.cc
  src/cli_args.cc
  src/cli_output.cc
  src/motion_commands.cc
  src/info_command.cc
  src/convert_command.cc
  src/positions_command.cc
  src/marker_file_commands.cc
  src/motion_input.cc
  src/analysis_io.cc
  src/analysis_commands.cc
  src/db_build_command.cc
  src/index_command.cc
  src/recognize_command.cc
  src/search_command.cc
  src/report_command.cc
  src/figure_png.cc
  src/dtw_command.cc
  src/segment_command.cc
  src/simulate_command.cc
  src/simulate_options.cc
  src/simulate_setup.cc
  src/overlay_command.cc
  src/cameras_command.cc
  src/capture_command.cc
  src/capture_run.cc
  src/capture_setup.cc
  src/detect_command.cc
  src/take_detections.cc
  src/calibrate_command.cc
  src/calibrate_rig_command.cc
  src/calibrate_rig_args.cc
  src/calibrate_rig_inputs.cc
  src/calibrate_floor_command.cc
  src/calibrate_compare_command.cc
  src/calibrate_intrinsics_command.cc
  src/reconstruct_command.cc
  src/reconstruct_steps.cc
  src/reconstruct_json.cc
  src/reconstruct_rigid_bodies.cc
  src/evaluate_command.cc
  src/demo_command.cc
  src/demo_runner.cc
  src/demo_stages.cc
  src/live_command.cc
  src/live_setup.cc)
target_include_directories(mocap PRIVATE src)
target_link_libraries(mocap PRIVATE mocap::core mocap::calib mocap::capture
  mocap::reconstruct mocap::simulators mocap::live mocap::live_streams CLI11::CLI11 nlohmann_json::nlohmann_json
  fmt::fmt opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_options(mocap PRIVATE ${MOCAP_WARNING_FLAGS})
target_compile_definitions(mocap PRIVATE MOCAP_LIVE_WEB_DIR="${MOCAP_LIVE_WEB_DIR}"
  MOCAP_LIVE_VENDOR_DIR="${MOCAP_LIVE_VENDOR_DIR}")
