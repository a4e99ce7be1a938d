// Segmentation of one body part's trajectory into primitive-motion candidates
// (the paper's Fig. 2-4): velocity sign changes per axis give candidate
// breakpoints, a variance check drops breakpoints that add nothing, and a
// spatial check over breakpoint triples keeps only middles that are the
// farthest point from the start or from the end.
#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include "mocap/core/analysis/point_sequence.h"
#include "mocap/core/kinematics.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

struct SegmentationOptions {
  // |V| <= this counts as zero velocity, metres per second. 0: literal (only
  // an exact 0 is zero).
  double zero_velocity_tolerance_m_per_s = 0.0;
  // Centred moving-average window (frames, odd; 1 = off) applied to the
  // positions before differentiating.
  int smoothing_window_frames = 1;
  // Step 3: a breakpoint is dropped when the variance of the positions
  // between it and the previous kept breakpoint is at most this (m^2, the sum
  // of the per-axis variances). 0: only exactly constant stretches go.
  double variance_threshold_m2 = 0.0;
  // Steps 4-6 (spatial check over triples). The literal algorithm has it.
  bool spatial_check = true;
  // When the spatial check takes the middle breakpoint M to "be" pmax (the
  // frame farthest from the start, or from the end, of the triple).
  enum class SpatialMatch {
    // M is pmax itself (the paper as printed). In 3-D the farthest frame is
    // rarely a frame where one axis turns, so on real data this removes
    // nearly every breakpoint.
    kExact,
    // pmax is at least as near to M (in frames) as to the start and the end:
    // M is the breakpoint that stands for the farthest point.
    kNearestBreakpoint,
  };
  SpatialMatch spatial_match = SpatialMatch::kExact;
};

// "exact", "nearest" (the command line's names).
std::string_view SpatialMatchName(SegmentationOptions::SpatialMatch match);
std::optional<SegmentationOptions::SpatialMatch> ParseSpatialMatch(std::string_view name);

// Everything off: the paper's Fig. 4 as printed (with its typos read as the
// prose and Fig. 3 mean them).
SegmentationOptions LiteralSegmentationOptions();
// Defaults for real 120 Hz marker data (documented next to the values).
SegmentationOptions DefaultSegmentationOptions();

struct Segmentation {
  // Frame indices of the surviving breakpoints, ascending. The first and last
  // frame are always breakpoints, so consecutive pairs give the segments.
  std::vector<int> breakpoints;
  // Candidates after step 2 and after step 3, for reports (Fig. 2, Fig. 5).
  // Both count the first and last frame, like `breakpoints`.
  int num_velocity_candidates = 0;
  int num_after_variance_check = 0;
  // Step 2's candidate frames themselves (with the first and last frame),
  // ascending, for Fig. 2 style plots.
  std::vector<int> velocity_candidates;

  // Segment k covers frames [breakpoints[k], breakpoints[k+1]] inclusive;
  // returned as half-open ranges [bp_k, bp_{k+1} + 1).
  std::vector<FrameRange> Segments() const;
};

// `positions_m`: one row per frame, one column per axis; rows with NaN are
// not allowed (fill or cut gaps first). Error on fewer than 2 frames, NaN, a
// non-positive frame rate or invalid options.
Result<Segmentation> SegmentTrajectory(
    const PointSequence& positions_m, double frame_rate_hz,
    const SegmentationOptions& options = DefaultSegmentationOptions());

// Joint `joint`'s positions over every frame of `trajectories`, as
// SegmentTrajectory takes them. InvalidArgument naming `joint_name`, the
// first frame without a position and its time.
Result<PointSequence> JointPositions(const JointTrajectories& trajectories, int joint,
                                     std::string_view joint_name);

}  // namespace mocap::analysis
