# capture: frame sources (V4L2, PS3 Eye, simulator adapter, replay), frame-set
# synchronisation, marker detection, recording. May use core.
mocap_add_library(capture
  SOURCES
    src/frame.cc
    src/frame_source.cc
    src/marker_detector.cc
    src/synchronizer.cc
    src/recording.cc
    src/session_text.cc
    src/detections_csv.cc
    src/pipeline.cc
    src/replay_source.cc
    src/frame_recorder.cc
    src/frame_files.cc
    src/ps3eye_protocol.cc
    src/pixel_conversion.cc
    src/v4l2_source.cc
    src/camera_discovery.cc
    src/ps3eye_source.cc
    src/camera_factory.cc
    src/capture_session.cc
    src/capture_report.cc
    src/camera_list.cc
  DEPS mocap::core
  PRIVATE_DEPS fmt::fmt opencv_core opencv_imgcodecs PkgConfig::LIBUSB)
