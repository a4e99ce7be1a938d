mocap_add_test(capture frame_source SOURCES frame_source_test.cc DEPS mocap::capture)
mocap_add_test(capture marker_detector SOURCES marker_detector_test.cc DEPS mocap::capture mocap::simulators
  mocap_testing_allocations)
mocap_add_test(capture synchronizer SOURCES synchronizer_test.cc DEPS mocap::capture mocap::simulators)
mocap_add_test(capture recording SOURCES recording_test.cc DEPS mocap::capture)
mocap_add_test(capture spsc_queue SOURCES spsc_queue_test.cc DEPS mocap::capture)
mocap_add_test(capture pipeline SOURCES pipeline_test.cc DEPS mocap::capture mocap::simulators)
mocap_add_test(capture replay_source SOURCES replay_source_test.cc DEPS mocap::capture mocap::simulators)
if(TARGET mocap_testing_v4l2)
  # The preload (linked, not LD_PRELOADed) intercepts open/ioctl of /dev nodes;
  # the shim, linked the same way, mmap of the emulated node.
  mocap_add_test(capture v4l2_source SOURCES v4l2_source_test.cc
    DEPS mocap::capture mocap_testing_v4l2
      -Wl,--no-as-needed umockdev-preload mocap_v4l2_mmap_shim -Wl,--as-needed
    LABELS umockdev)
  target_compile_definitions(capture_v4l2_source_test PRIVATE
    MOCAP_V4L2_MMAP_SHIM_PATH="$<TARGET_FILE:mocap_v4l2_mmap_shim>")
  mocap_add_test(capture camera_discovery SOURCES camera_discovery_test.cc
    DEPS mocap::capture mocap_testing_v4l2 -Wl,--no-as-needed umockdev-preload -Wl,--as-needed
    LABELS umockdev)
endif()
mocap_add_test(capture ps3eye_protocol SOURCES ps3eye_protocol_test.cc DEPS mocap::capture)
mocap_add_test(capture pixel_conversion SOURCES pixel_conversion_test.cc DEPS mocap::capture)
if(TARGET mocap_testing_ps3eye)
  mocap_add_test(capture ps3eye_source SOURCES ps3eye_source_test.cc
    DEPS mocap::capture mocap_testing_ps3eye -Wl,--no-as-needed umockdev-preload -Wl,--as-needed
    LABELS umockdev)
endif()
mocap_add_test(capture capture_session SOURCES capture_session_test.cc DEPS mocap::capture mocap::simulators)
mocap_add_test(capture camera_factory SOURCES camera_factory_test.cc DEPS mocap::capture)
mocap_add_test(capture capture_report SOURCES capture_report_test.cc DEPS mocap::capture)
mocap_add_test(capture camera_list SOURCES camera_list_test.cc DEPS mocap::capture)
