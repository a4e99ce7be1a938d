# simulators: virtual rig, performer, marker set, IR renderer, timing model,
# emulated devices. May use core, calib and capture.
mocap_add_library(simulators
  SOURCES
    src/virtual_rig.cc
    src/timing_model.cc
  DEPS mocap::core mocap::calib mocap::capture)
