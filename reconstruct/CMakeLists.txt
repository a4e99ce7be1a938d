# reconstruct: correspondence, triangulation, tracking, labelling, gap
# filling, skeleton solving, TRC/C3D files. May use core and calib.
mocap_add_library(reconstruct
  SOURCES
    src/marker_trajectories.cc
    src/marker_set.cc
    src/triangulation.cc
    src/tracker.cc
    src/labelling_model.cc
    src/labelling_search.cc
    src/labelling.cc
    src/gap_filling.cc
    src/skeleton_solver.cc
    src/trc.cc
    src/c3d_format.cc
    src/c3d_reader.cc
    src/c3d_writer.cc
    src/marker_files.cc
    src/marker_file_info.cc
    src/reconstruction.cc
    src/evaluation.cc
    src/live_skeleton.cc
    src/rigid_body.cc
    src/rigid_body_tracker.cc
    src/rigid_body_take.cc
  DEPS mocap::core mocap::calib Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp fmt::fmt Ceres::ceres)
