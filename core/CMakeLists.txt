# core: shared vocabulary, the motion model and its file formats, and the
# analysis core of the paper. Uses nothing of ours.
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
    src/file_io.cc
    src/file_glob.cc
    src/safe_text.cc
    src/json_text.cc
    src/htr.cc
    src/bvh.cc
    src/asf_amc.cc
    src/text.cc
    src/csv.cc
    src/joint_csv.cc
    src/analysis/dtw.cc
    src/analysis/segmentation.cc
    src/analysis/clustering.cc
    src/analysis/dtw_pairwise.cc
    src/analysis/motion_library.cc
    src/analysis/recognition.cc
    src/analysis/labels.cc
    src/analysis/motion_database.cc
    src/analysis/evaluation.cc
    src/analysis/point_csv.cc
    src/analysis/listing.cc
    src/analysis/paper_report.cc
    src/analysis/report_figures.cc
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS SQLite::SQLite3)
