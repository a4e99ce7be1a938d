# simulators: virtual rig, performer, marker set, IR renderer, timing model,
# emulated devices. May use core, calib and capture.
mocap_add_library(simulators
  SOURCES
    src/virtual_rig.cc
    src/timing_model.cc
    src/scene.cc
    src/performer.cc
    src/calisthenics.cc
    src/props.cc
    src/rigid_props.cc
    src/ir_renderer.cc
    src/frame_source.cc
    src/take_writer.cc
    src/simulated_camera.cc
    src/simulated_capture.cc
    src/take_reader.cc
    src/detection_truth.cc
    src/demo_report.cc
    src/scene_setup.cc
    src/take_detections.cc
    src/truth_overlay.cc
  DEPS mocap::core mocap::calib mocap::capture
  PRIVATE_DEPS fmt::fmt nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
