// Reconstruction end to end: frame sets of 2-D detections to labelled 3-D
// markers (tracking + labelling, the real-time path), and offline the whole
// take: labels carried back to the start of each track, gaps filled,
// optional smoothing, and the skeleton solved.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mocap/calib/observations.h"
#include "mocap/calib/rig.h"
#include "mocap/core/motion.h"
#include "mocap/core/status.h"
#include "mocap/reconstruct/gap_filling.h"
#include "mocap/reconstruct/labelling.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/marker_trajectories.h"
#include "mocap/reconstruct/skeleton_solver.h"
#include "mocap/reconstruct/tracker.h"

namespace mocap::reconstruct {

struct ReconstructionOptions {
  TrackerOptions tracker;
  LabellingOptions labelling;
  GapFillOptions gap_fill;
  bool fill_gaps = true;
  // Zero-phase low-pass of the labelled trajectories, Hz; 0: raw per-frame
  // triangulation. 10 Hz keeps human movement (calisthenics: < 5 Hz) and
  // halves the triangulation noise of the default rig (docs/results.md).
  double lowpass_cutoff_hz = 10.0;
  bool solve_skeleton = true;
  SkeletonSolveOptions skeleton;
  // Tracking gate from the marker set: this share of its smallest marker
  // spacing (if smaller than tracker.prediction_gate_m), in (0, 0.5].
  double gate_fraction_of_spacing = 0.4;
};
Status ValidateReconstructionOptions(const ReconstructionOptions& options);

// One frame set's labelled markers.
struct LabelledFrame {
  std::int64_t frame = 0;
  double time_s = 0.0;
  std::vector<TrackedPoint> points;
  std::vector<int> labels;  // per point: marker index in the set, or -1
};

// The real-time path: Process() one frame set after another.
class RealtimeReconstructor {
 public:
  // Fails on an invalid rig, marker set or options.
  static Result<RealtimeReconstructor> Create(const calib::Rig& rig, const MarkerSet& set,
                                              const ReconstructionOptions& options);
  RealtimeReconstructor(RealtimeReconstructor&&) noexcept;
  RealtimeReconstructor& operator=(RealtimeReconstructor&&) noexcept;
  ~RealtimeReconstructor();

  // Replaces `out`'s contents (its storage is reused: no allocation in
  // steady state).
  void Process(const calib::BlobFrame& frame, double time_s, LabelledFrame& out);

  const MarkerTracker& tracker() const;
  const Labeller& labeller() const;
  const ReconstructionOptions& options() const;

 private:
  struct Impl;
  explicit RealtimeReconstructor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct ReconstructionSummary {
  std::int64_t frames = 0;
  std::int64_t points = 0;  // triangulated points, all frames
  std::int64_t labelled_points = 0;
  std::int64_t unlabelled_points = 0;  // left out of the trajectories
  std::int64_t single_ray_points = 0;
  std::int64_t relabelled_points = 0;  // labelled offline from their track's later label
  std::int64_t tracks = 0;
  TrackerStats tracker;
  LabellingStats labelling;
  GapFillStats gap_fill;
  std::optional<SkeletonSolveSummary> skeleton;
  double seconds = 0.0;        // wall time of the whole reconstruction
  std::string Report() const;  // a few lines
};

struct ReconstructionResult {
  MarkerTrajectories trajectories;  // the set's markers, world frame, rig up axis
  std::optional<Motion> motion;     // the solved skeleton (solve_skeleton)
  ReconstructionSummary summary;
};

// `frames` in order, with the instant of each in `times_s` (seconds from the
// take's start); the output frame rate is `frame_rate_hz` and its frame 0
// is frames[0]. Missing frame sets (index gaps) become missing rows.
Result<ReconstructionResult> ReconstructTake(const calib::Rig& rig, const MarkerSet& set,
                                             std::span<const calib::BlobFrame> frames,
                                             std::span<const double> times_s, double frame_rate_hz,
                                             const ReconstructionOptions& options = {});

}  // namespace mocap::reconstruct
