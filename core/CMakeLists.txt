# core: shared vocabulary, the motion model and its file formats, and (later)
# the analysis core of the paper. Uses nothing of ours.
mocap_add_library(core
  SOURCES
    src/status.cc
    src/rigid_transform.cc
    src/euler.cc
    src/skeleton.cc
    src/motion.cc
    src/kinematics.cc
    src/body_parts.cc
    src/motion_file.cc
    src/htr.cc
    src/bvh.cc
    src/asf_amc.cc
    src/internal/text.cc
  DEPS Eigen3::Eigen)
