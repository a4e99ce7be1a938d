# calib: camera models, the rig file, intrinsic and wand calibration (Ceres),
# floor. May use core.
mocap_add_library(calib
  SOURCES
    src/camera_model.cc
    src/rig.cc
  DEPS mocap::core Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp)
