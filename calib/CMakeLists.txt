# calib: camera models, the rig file, intrinsic and wand calibration (Ceres),
# floor. May use core. No sources yet: the calibration issue fills it.
mocap_add_library(calib INTERFACE DEPS mocap::core)
