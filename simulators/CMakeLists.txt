# simulators: virtual rig, performer, marker set, IR renderer, timing model,
# emulated devices. May use core, calib and capture. No sources yet.
mocap_add_library(simulators INTERFACE
  DEPS mocap::core mocap::calib mocap::capture)
