// A reconstruction measured against the truth: which true marker samples it
// reconstructed, how far its markers are from the true ones, whether they
// carry the right labels, which are ghosts, and how far its joint angles
// are from the true motion's. The truth is a simulated take's
// (simulators/take_reader.h); the result is matched to it in time by the
// offset that fits best, to a thousandth of a frame for free-running takes.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mocap/core/motion.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/marker_trajectories.h"
#include "mocap/reconstruct/skeleton_solver.h"

namespace mocap::reconstruct {

struct ReconstructionEvaluation {
  int frame_offset = 0;                    // result row r is truth frame r + frame_offset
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
  std::vector<JointAngleError> joint_angles;  // with both motions

  double reconstructed_percent() const {
    return visible_samples > 0 ? 100.0 * reconstructed_samples / visible_samples : 0.0;
  }
  double labelled_correct_percent() const {
    return measured > 0 ? 100.0 * correctly_labelled / measured : 0.0;
  }
};

// The truth, per frame and marker.
struct MarkerTruth {
  std::vector<std::string> names;
  std::vector<double> frame_times_s;         // per frame, from the take's time 0
  std::vector<Eigen::Vector3d> positions_m;  // [frame * names.size() + marker], NaN where absent
  std::vector<std::uint8_t> views;           // same layout: cameras that saw the sample
  double exposure_s = 0.0;                   // the take's exposure (sets are stamped at its start)
  bool free_running = false;                 // cameras not triggered: sets at a phase of their own
  int num_frames() const { return static_cast<int>(frame_times_s.size()); }
};

struct EvaluationOptions {
  double ghost_distance_m = 0.02;  // further than this from every true marker: a ghost
  int max_offset_frames = 600;     // time alignment search range
};

// `solved` and `true_motion` (both or neither): the solved skeleton (frame
// 0 = result row 0) and the true one (frame 0 at the take's time 0).
Result<ReconstructionEvaluation> EvaluateReconstruction(const MarkerTruth& truth,
                                                        const MarkerTrajectories& result,
                                                        const Motion* solved,
                                                        const Motion* true_motion,
                                                        const EvaluationOptions& options = {});

}  // namespace mocap::reconstruct
