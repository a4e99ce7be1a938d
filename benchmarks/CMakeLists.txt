# Google Benchmark executables (never timed tests). Build with the default
# MOCAP_BENCHMARKS=ON and run e.g. build/release/benchmarks/motion_io_benchmark.
mocap_add_benchmark(motion_io SOURCES motion_io_benchmark.cc DEPS mocap::core mocap_testing)
mocap_add_benchmark(dtw SOURCES dtw_benchmark.cc DEPS mocap::core)
mocap_add_benchmark(analysis SOURCES analysis_benchmark.cc DEPS mocap::core)
mocap_add_benchmark(ir_render SOURCES ir_render_benchmark.cc DEPS mocap::simulators)
mocap_add_benchmark(marker_detection SOURCES marker_detection_benchmark.cc DEPS mocap::capture mocap::simulators
  opencv_core opencv_imgproc opencv_features2d)
mocap_add_benchmark(capture_pipeline SOURCES capture_pipeline_benchmark.cc DEPS mocap::capture mocap::simulators)
mocap_add_benchmark(calibration SOURCES calibration_benchmark.cc DEPS mocap::calib mocap::simulators)
mocap_add_benchmark(reconstruction SOURCES reconstruction_benchmark.cc DEPS mocap::reconstruct mocap::simulators mocap_testing_scenes)
mocap_add_benchmark(live_console SOURCES live_console_benchmark.cc DEPS mocap::live mocap::simulators)
# The console's frame thread is internal to apps/live.
target_include_directories(live_console_benchmark PRIVATE ${CMAKE_SOURCE_DIR}/apps/live/src)
mocap_add_benchmark(rigid_body SOURCES rigid_body_benchmark.cc DEPS mocap::reconstruct mocap::live_streams mocap_testing_scenes)
