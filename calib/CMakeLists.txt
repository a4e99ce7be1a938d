# calib: camera models, the rig file, intrinsic and wand calibration (Ceres),
# floor. May use core.
mocap_add_library(calib
  SOURCES
    src/camera_model.cc
    src/rig.cc
    src/starter_rig.cc
    src/geometry.cc
    src/observations.cc
    src/wand.cc
    src/wand_identification.cc
    src/rig_calibration.cc
    src/floor.cc
    src/calibration_report.cc
    src/intrinsic_calibration.cc
    src/intrinsic_report.cc
    src/floor_report.cc
    src/rig_compare.cc
  DEPS mocap::core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS yaml-cpp fmt::fmt Ceres::ceres opencv_core opencv_imgproc opencv_imgcodecs
    opencv_calib3d opencv_aruco)
