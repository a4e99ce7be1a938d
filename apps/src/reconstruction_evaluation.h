// Reconstruction results measured against a simulated take's truth
// (markers.csv, truth_2d.csv, motion.htr).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "mocap/core/motion.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_trajectories.h"
#include "mocap/reconstruct/skeleton_solver.h"

namespace mocap::apps {

struct ReconstructionEvaluation {
  int frame_offset = 0;  // result row r is truth frame r + frame_offset
  std::int64_t visible_samples = 0;        // truth samples seen by >= 2 cameras
  std::int64_t reconstructed_samples = 0;  // of them, in the result (measured)
  std::int64_t measured = 0;               // result samples from rays, matched to a marker
  std::int64_t single_ray = 0;             // of them, from one ray
  std::int64_t correctly_labelled = 0;     // of `measured`
  std::int64_t ghosts = 0;                 // result samples near no true marker
  std::int64_t filled = 0;                 // gap-filled samples, matched
  double rms_error_mm = 0.0;               // measured samples (2+ rays)
  double p95_error_mm = 0.0;
  double max_error_mm = 0.0;
  double single_ray_rms_mm = 0.0;
  double filled_rms_mm = 0.0;
  std::vector<reconstruct::JointAngleError> joint_angles;  // with a motion

  double reconstructed_percent() const {
    return visible_samples > 0 ? 100.0 * reconstructed_samples / visible_samples : 0.0;
  }
  double labelled_correct_percent() const {
    return measured > 0 ? 100.0 * correctly_labelled / measured : 0.0;
  }
};

struct EvaluationOptions {
  double ghost_distance_m = 0.02;  // further than this from every true marker: a ghost
  int max_offset_frames = 600;     // time alignment search range
};

// `motion` (may be null): the solved skeleton, frame 0 = result row 0.
Result<ReconstructionEvaluation> EvaluateReconstruction(
    const std::filesystem::path& take, const reconstruct::MarkerTrajectories& result,
    const Motion* motion, const EvaluationOptions& options = {});

}  // namespace mocap::apps
