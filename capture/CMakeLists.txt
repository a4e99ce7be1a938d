# capture: frame sources (V4L2, PS3 Eye, simulator adapter, replay), frame-set
# synchronisation, marker detection, recording. May use core. No sources yet.
mocap_add_library(capture INTERFACE DEPS mocap::core)
