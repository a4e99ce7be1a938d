// Segmentation of one trajectory (Osaki & Uehara, Fig. 2-4; restated in
// shared/notes/analysis-core.md section 1). Comments saying "Interpretation"
// mark where the paper is silent or its pseudocode has a typo, and what we
// read there.
#include "mocap/core/analysis/segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

#include "mocap/core/text.h"
#include "mocap/core/time.h"

namespace mocap::analysis {
namespace {

using text::FormatSignificant;

Status Validate(const PointSequence& p, double frame_rate_hz, const SegmentationOptions& o) {
  if (p.rows() < 2) {
    return InvalidArgumentError("SegmentTrajectory: need at least 2 frames, got " +
                                std::to_string(p.rows()));
  }
  if (p.cols() < 1) {
    return InvalidArgumentError("SegmentTrajectory: positions have no axes (0 columns)");
  }
  if (!std::isfinite(frame_rate_hz) || frame_rate_hz <= 0) {
    return InvalidArgumentError("SegmentTrajectory: frame rate must be positive and finite, got " +
                                FormatSignificant(frame_rate_hz) + " Hz");
  }
  if (!std::isfinite(o.zero_velocity_tolerance_m_per_s) || o.zero_velocity_tolerance_m_per_s < 0) {
    return InvalidArgumentError(
        "SegmentTrajectory: zero_velocity_tolerance_m_per_s must be >= 0 and finite, got " +
        FormatSignificant(o.zero_velocity_tolerance_m_per_s));
  }
  if (o.smoothing_window_frames < 1 || o.smoothing_window_frames % 2 == 0) {
    return InvalidArgumentError(
        "SegmentTrajectory: smoothing_window_frames must be odd and >= 1 (1 = off), got " +
        std::to_string(o.smoothing_window_frames));
  }
  if (!std::isfinite(o.variance_threshold_m2) || o.variance_threshold_m2 < 0) {
    return InvalidArgumentError(
        "SegmentTrajectory: variance_threshold_m2 must be >= 0 and finite, got " +
        FormatSignificant(o.variance_threshold_m2));
  }
  for (Eigen::Index f = 0; f < p.rows(); ++f) {
    for (Eigen::Index a = 0; a < p.cols(); ++a) {
      if (!std::isfinite(p(f, a))) {
        return InvalidArgumentError("SegmentTrajectory: position at frame " + std::to_string(f) +
                                    ", axis " + std::to_string(a) + " is " +
                                    FormatSignificant(p(f, a)) +
                                    " (missing sample); fill or cut gaps first");
      }
    }
  }
  return Status::Ok();
}

// Centred moving average over `window` frames (odd). Interpretation of the
// edges: the window shrinks symmetrically (frame f averages f-h..f+h with
// h = min(half window, f, last - f)), so every output frame stays centred on
// its input frame (no phase shift, which would move breakpoints) and the end
// frames keep their raw positions.
PointSequence Smooth(const PointSequence& p, int window) {
  if (window == 1) return p;
  const int n = static_cast<int>(p.rows());
  const int half = window / 2;
  PointSequence out(p.rows(), p.cols());
  for (int f = 0; f < n; ++f) {
    const int h = std::min({half, f, n - 1 - f});
    out.row(f) = p.middleRows(f - h, 2 * h + 1).colwise().mean();
  }
  return out;
}

// Step 2: velocity-based candidates, with the first and last frames added.
//
// Velocity: V[i] = (p[i] - p[i-1]) * rate for i = 1..n-1 (backward
// difference, metres per second), so V[i] belongs to the step from frame i-1
// to frame i. Breakpoint convention: the change between V[i] and V[i+1] is
// put at frame i, the frame both steps share. Then a peak (p rises into
// frame i and falls out of it) is marked at the peak frame i itself, +->0 at
// the frame where the motion stops and 0->+ at the last frame before it
// starts. This is the paper's "(V[i-1], V[i]) -> bp = i" with its V read as a
// forward difference (V_paper[i] = p[i+1] - p[i]); candidates are therefore
// frames 1..n-2.
//
// The six transitions of Fig. 4 (+->-, -->+, 0->+, 0->-, +->0, -->0) are
// exactly the ordered pairs of different states among {+, 0, -}, so a
// candidate is a change of state. "0" is |V| <= tolerance (tolerance 0: only
// an exact zero, the literal algorithm). Candidates of all axes are united.
//
// Interpretation: the first and last frames are always breakpoints; the
// paper does not say so, but segments must cover the whole trajectory, and
// the spatial check needs a start and an end around the first and last
// candidate.
std::vector<int> VelocityCandidates(const PointSequence& p, double frame_rate_hz,
                                    double tolerance_m_per_s) {
  const int n = static_cast<int>(p.rows());
  auto state = [&](int i, Eigen::Index axis) {  // state of V[i], i >= 1
    const double v = (p(i, axis) - p(i - 1, axis)) * frame_rate_hz;
    if (std::abs(v) <= tolerance_m_per_s) return 0;
    return v > 0 ? 1 : -1;
  };
  std::vector<int> bp = {0};
  for (int i = 1; i + 1 < n; ++i) {
    bool change = false;
    for (Eigen::Index a = 0; a < p.cols() && !change; ++a) change = state(i, a) != state(i + 1, a);
    if (change) bp.push_back(i);  // ascending and unique by construction
  }
  bp.push_back(n - 1);
  return bp;
}

// Running variance of the positions from one start frame on (Welford, per
// axis). Values are taken relative to the start frame's position so that an
// exactly constant stretch gives exactly 0 (the literal threshold 0 relies on
// that) and a large constant offset costs no precision.
class StretchVariance {
 public:
  StretchVariance(const PointSequence& p, int start) : p_(p) { Restart(start); }

  // Forgets everything and starts a stretch holding frame `start` only.
  void Restart(int start) {
    origin_ = p_.row(start);
    mean_ = Eigen::RowVectorXd::Zero(p_.cols());
    m2_ = Eigen::RowVectorXd::Zero(p_.cols());
    count_ = 1;
    last_ = start;
  }

  // Adds frames last+1..frame.
  void ExtendTo(int frame) {
    for (int f = last_ + 1; f <= frame; ++f) {
      ++count_;
      const Eigen::RowVectorXd x = p_.row(f) - origin_;
      const Eigen::RowVectorXd delta = x - mean_;
      mean_ += delta / static_cast<double>(count_);
      m2_ += delta.cwiseProduct(x - mean_);
    }
    last_ = std::max(last_, frame);
  }

  // Sum over axes of the population variances, m^2.
  double Value() const { return m2_.sum() / static_cast<double>(count_); }

 private:
  const PointSequence& p_;
  Eigen::RowVectorXd origin_;
  Eigen::RowVectorXd mean_;
  Eigen::RowVectorXd m2_;
  int count_ = 0;
  int last_ = 0;
};

// Step 3: for consecutive breakpoints bp[i], bp[j], the variance of the
// positions over frames bp[i]..bp[j] (inclusive) is compared with the
// threshold; at or below it bp[j] goes and the next breakpoint is compared
// against bp[i] (so the stretch grows until it moves enough).
//
// Interpretation: "small" is `<= threshold` so that threshold 0 removes
// exactly constant stretches (the literal reading) and nothing else. The
// last frame is never removed (segments must cover the trajectory): when the
// final stretch is flat, the kept breakpoint before it goes instead, so the
// flat tail joins the last moving segment, as a flat stretch elsewhere joins
// the segment after it. The merged stretch is not tested again: its moving
// part already passed. A trajectory flat throughout keeps its two ends.
std::vector<int> VarianceCheck(const PointSequence& p, const std::vector<int>& bp,
                               double threshold_m2) {
  std::vector<int> kept = {bp.front()};
  StretchVariance variance(p, bp.front());
  for (std::size_t j = 1; j < bp.size(); ++j) {
    variance.ExtendTo(bp[j]);
    const bool flat = variance.Value() <= threshold_m2;
    const bool last = j + 1 == bp.size();
    if (flat && !last) continue;  // drop bp[j]
    if (flat && last && kept.size() > 1) kept.pop_back();
    kept.push_back(bp[j]);
    variance.Restart(bp[j]);
  }
  return kept;
}

// Steps 4-6 (Fig. 3): triples start F = bp[i], middle M = bp[i+1], end
// L = bp[i+2]. Over frames k in [F, L], pmax1 is the frame farthest from F and
// pmax2 the frame farthest from L (formula (2) for single points: Euclidean
// distance over all axes). M stays when it is pmax1 or pmax2, and i
// advances; otherwise M goes and the test repeats with the next breakpoint
// as the middle (same F). F and L are never removed here, so the first and
// last frames survive.
//
// Interpretations: the printed "pmax2 = D2" is read as "pmax2 = i", "end =
// bp[i+1]" as end = bp[i+2] (the triple of the prose and Fig. 3), and the
// stray "(start < i < end)" as the same closed range [F, L] as D1 (F and L
// themselves can be the farthest points, which is what rejects a middle as
// in Fig. 3 (b)). The removed middle's triple before it (bp[i-1], bp[i], M)
// is not revisited, as in Fig. 4 step 6 ("go to step 5" with the same i).
//
// Interpretation of "M is pmax" (SpatialMatch):
// - kExact: M is one of the farthest frames: M counts as pmax1 (pmax2) when
//   no frame is strictly farther from F (L) than M. The pseudocode's strict
//   `max < D` keeps the first maximum instead; the two differ only on exact
//   ties, which in practice need a constant stretch, and the variance check
//   has already merged those.
// - kNearestBreakpoint: the farthest frame is at least as near to M as to F
//   and to L, in frames. Breakpoints are frames where one axis turns; the
//   frame farthest in 3-D usually lies a few frames away from all of them,
//   and exact matching then drops the breakpoint of every swing (the retest
//   chain keeps extending L past the true turning point). Ties (equal
//   distances, rare outside constant stretches): the first farthest frame
//   from F and the last farthest from L, so that reversing time maps the
//   rule onto itself.
// Squared distances are compared, which orders the same. Cost: one pass over
// [F, L] per test, so quadratic in the worst case (a long run of removals
// rescans a growing range). On the 4592 frames of CMU 13_29: under 10 ms
// per part with the defaults, up to 60 ms with the literal options.
std::vector<int> SpatialCheck(const PointSequence& p, std::vector<int> bp,
                              SegmentationOptions::SpatialMatch match) {
  auto distance2 = [&](int a, int b) { return (p.row(a) - p.row(b)).squaredNorm(); };
  std::size_t i = 0;
  while (i + 2 < bp.size()) {
    const int f = bp[i];
    const int m = bp[i + 1];
    const int l = bp[i + 2];
    // First frame farthest from F, last frame farthest from L.
    int pmax1 = f;
    int pmax2 = l;
    double max1 = 0;
    double max2 = 0;
    for (int k = f; k <= l; ++k) {
      const double d1 = distance2(k, f);
      if (d1 > max1) {
        max1 = d1;
        pmax1 = k;
      }
      const double d2 = distance2(k, l);
      if (d2 >= max2) {
        max2 = d2;
        pmax2 = k;
      }
    }
    bool keep = false;
    if (match == SegmentationOptions::SpatialMatch::kExact) {
      keep = distance2(m, f) >= max1 || distance2(m, l) >= max2;
    } else {
      auto stands_for = [&](int pmax) {
        const int to_m = std::abs(pmax - m);
        return to_m <= pmax - f && to_m <= l - pmax;
      };
      keep = stands_for(pmax1) || stands_for(pmax2);
    }
    if (keep) {
      ++i;
    } else {
      bp.erase(bp.begin() + static_cast<std::ptrdiff_t>(i) + 1);
    }
  }
  return bp;
}

}  // namespace

SegmentationOptions LiteralSegmentationOptions() {
  SegmentationOptions o;
  o.zero_velocity_tolerance_m_per_s = 0.0;
  o.smoothing_window_frames = 1;
  o.variance_threshold_m2 = 0.0;
  o.spatial_check = true;
  o.spatial_match = SegmentationOptions::SpatialMatch::kExact;
  return o;
}

// Chosen on CMU subject 13, trial 29 (13.asf + 13_29.amc: 4592 frames at
// 120 Hz, 38.3 s of calisthenics), joint trajectories in the body frame
// (TrajectoryFrame::kRoot), by looking at the left wrist's breakpoints in the
// jumping jacks (frames 0-467, about 3.5 repetitions of ~130 frames): these
// options put one breakpoint at each top and each bottom of the arm swing,
// 2 segments per repetition (0 63 129 194 270 331 402 461 ...).
// - Smoothing 9 frames (75 ms; first zero of the moving average at 13 Hz,
//   well above the few Hz of body movement) cuts the left wrist's velocity
//   candidates from 1074 to 442.
// - Zero velocity at 0.1 m/s: a hand drifting slower than that is at rest.
// - Variance 1e-3 m^2 (RMS spread 3.2 cm; a straight sweep shorter than
//   sqrt(12 * 1e-3) = 11 cm): drops the pairs of breakpoints a few frames
//   apart around a slow turn (the frames where x and y turn, e.g. 63 and 69)
//   and the wiggles of a part that is not doing the exercise.
// - kNearestBreakpoint: with kExact the spatial check keeps only the two end
//   frames of the 136 left-wrist breakpoints left after the variance check
//   (see SpatialCheck).
// Segments on 13_29 with these options (velocity candidates, after the
// variance check, segments): left wrist 442/136/41, right wrist 476/158/44,
// left elbow 436/116/40, right elbow 462/133/43, left knee 408/70/31, right
// knee 358/60/22, left foot 358/77/34, right foot 444/83/29; about 1 segment
// per second for arms, 0.6-0.9 for legs (which rest in the arm exercises).
// The counts change little around these values (tolerance 0.05-0.2 m/s,
// window 5-15, variance 5e-4-2e-3 m^2 give 40-43 left-wrist segments).
// Smoothing is in frames: for other rates scale the window with the rate.
SegmentationOptions DefaultSegmentationOptions() {
  SegmentationOptions o;
  o.zero_velocity_tolerance_m_per_s = 0.1;
  o.smoothing_window_frames = 9;
  o.variance_threshold_m2 = 1e-3;
  o.spatial_check = true;
  o.spatial_match = SegmentationOptions::SpatialMatch::kNearestBreakpoint;
  return o;
}

std::vector<FrameRange> Segmentation::Segments() const {
  std::vector<FrameRange> segments;
  for (std::size_t k = 0; k + 1 < breakpoints.size(); ++k) {
    segments.push_back({breakpoints[k], breakpoints[k + 1] + 1});
  }
  return segments;
}

Result<Segmentation> SegmentTrajectory(const PointSequence& positions_m, double frame_rate_hz,
                                       const SegmentationOptions& options) {
  MOCAP_RETURN_IF_ERROR(Validate(positions_m, frame_rate_hz, options));
  // Interpretation: the variance and spatial checks look at the smoothed
  // positions too. Candidates are extrema of the smoothed signal; testing
  // them against the raw one would let noise decide which neighbouring
  // frame is "the farthest" and drop good breakpoints.
  const PointSequence p = Smooth(positions_m, options.smoothing_window_frames);
  Segmentation result;
  std::vector<int> bp =
      VelocityCandidates(p, frame_rate_hz, options.zero_velocity_tolerance_m_per_s);
  result.velocity_candidates = bp;
  result.num_velocity_candidates = static_cast<int>(bp.size());
  bp = VarianceCheck(p, bp, options.variance_threshold_m2);
  result.num_after_variance_check = static_cast<int>(bp.size());
  if (options.spatial_check) bp = SpatialCheck(p, std::move(bp), options.spatial_match);
  result.breakpoints = std::move(bp);
  return result;
}

std::string_view SpatialMatchName(SegmentationOptions::SpatialMatch match) {
  return match == SegmentationOptions::SpatialMatch::kExact ? "exact" : "nearest";
}

std::optional<SegmentationOptions::SpatialMatch> ParseSpatialMatch(std::string_view name) {
  if (name == "exact") return SegmentationOptions::SpatialMatch::kExact;
  if (name == "nearest") return SegmentationOptions::SpatialMatch::kNearestBreakpoint;
  return std::nullopt;
}

Result<PointSequence> JointPositions(const JointTrajectories& trajectories, int joint,
                                     std::string_view joint_name) {
  PointSequence positions_m = trajectories.positions_m.middleCols(3 * joint, 3);
  for (Eigen::Index f = 0; f < positions_m.rows(); ++f) {
    if (!positions_m.row(f).allFinite()) {
      char time[32];
      std::snprintf(time, sizeof(time), "%.3f", SampleTime(f, trajectories.frame_rate_hz).count());
      return InvalidArgumentError(
          "segment '" + std::string(joint_name) + "' has no position at frame " +
          std::to_string(f) + " (t = " + time +
          " s; missing sample here or in a parent segment); fill or cut the gap first");
    }
  }
  return positions_m;
}

}  // namespace mocap::analysis
