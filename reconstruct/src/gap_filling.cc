#include "mocap/reconstruct/gap_filling.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "mocap/calib/geometry.h"

namespace mocap::reconstruct {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool IsOriginal(const MarkerTrajectories& t, std::size_t k) {
  // Support for fills is measured data only: a filled sample would carry its
  // own error into the next fill.
  return t.positions_m[k].allFinite() && t.source[k] != SampleSource::kFilled;
}

// Natural cubic spline through (x_i, y_i), x strictly increasing, evaluated at
// `x`. Two knots give the straight line; the spline's second derivative is 0
// at both ends, so it does not swing past the support at the gap edges.
class NaturalSpline {
 public:
  // Knots: at least two.
  void Fit(const std::vector<double>& x, const std::vector<Eigen::Vector3d>& y) {
    x_ = x;
    y_ = y;
    m_.assign(x.size(), Eigen::Vector3d::Zero());
    const std::size_t n = x_.size();
    if (n < 3) return;
    // Tridiagonal system for the second derivatives at the inner knots
    // (Thomas algorithm; diagonally dominant, so no pivoting needed).
    std::vector<double> diag(n, 0.0), upper(n, 0.0);
    std::vector<Eigen::Vector3d> rhs(n, Eigen::Vector3d::Zero());
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const double h0 = x_[i] - x_[i - 1];
      const double h1 = x_[i + 1] - x_[i];
      const double lower = h0;
      diag[i] = 2.0 * (h0 + h1);
      upper[i] = h1;
      rhs[i] = 6.0 * ((y_[i + 1] - y_[i]) / h1 - (y_[i] - y_[i - 1]) / h0);
      if (i > 1) {
        const double w = lower / diag[i - 1];
        diag[i] -= w * upper[i - 1];
        rhs[i] -= w * rhs[i - 1];
      }
    }
    for (std::size_t i = n - 2; i >= 1; --i) {
      m_[i] = (rhs[i] - upper[i] * m_[i + 1]) / diag[i];
      if (i == 1) break;
    }
  }

  Eigen::Vector3d operator()(double x) const {
    std::size_t i = 0;
    while (i + 2 < x_.size() && x > x_[i + 1]) ++i;
    const double h = x_[i + 1] - x_[i];
    const double a = (x_[i + 1] - x) / h;
    const double b = (x - x_[i]) / h;
    return a * y_[i] + b * y_[i + 1] +
           ((a * a * a - a) * m_[i] + (b * b * b - b) * m_[i + 1]) * (h * h / 6.0);
  }

 private:
  std::vector<double> x_;
  std::vector<Eigen::Vector3d> y_;
  std::vector<Eigen::Vector3d> m_;  // second derivatives at the knots
};

// Rigid groups of the trajectories' markers from the marker set.
struct RigidModel {
  // Per trajectory marker: its offset in its segment's frame (if the set
  // has it) and the other trajectory markers of that segment.
  std::vector<std::optional<Eigen::Vector3d>> offset_m;
  std::vector<std::vector<int>> neighbours;
};

RigidModel MakeRigidModel(const MarkerTrajectories& t, const MarkerSet* set) {
  RigidModel model;
  model.offset_m.resize(static_cast<std::size_t>(t.num_markers()));
  model.neighbours.resize(static_cast<std::size_t>(t.num_markers()));
  if (set == nullptr) return model;
  std::vector<int> segment(static_cast<std::size_t>(t.num_markers()), -1);
  for (int m = 0; m < t.num_markers(); ++m) {
    const int s = set->FindMarker(t.marker_names[static_cast<std::size_t>(m)]);
    if (s < 0) continue;
    const MarkerModel& marker = set->markers[static_cast<std::size_t>(s)];
    segment[static_cast<std::size_t>(m)] = marker.segment.value();
    model.offset_m[static_cast<std::size_t>(m)] = marker.offset_in_segment_m;
  }
  for (int m = 0; m < t.num_markers(); ++m) {
    if (segment[static_cast<std::size_t>(m)] < 0) continue;
    for (int o = 0; o < t.num_markers(); ++o) {
      if (o != m && segment[static_cast<std::size_t>(o)] == segment[static_cast<std::size_t>(m)]) {
        model.neighbours[static_cast<std::size_t>(m)].push_back(o);
      }
    }
  }
  return model;
}

// world_from_segment at `frame` from the measured neighbours of `marker`
// (at least three, not collinear), fitted to their model offsets.
std::optional<RigidTransform> FitSegment(const MarkerTrajectories& t, const RigidModel& model,
                                         int marker, int frame,
                                         std::vector<Eigen::Vector3d>& model_points,
                                         std::vector<Eigen::Vector3d>& world_points) {
  model_points.clear();
  world_points.clear();
  for (const int o : model.neighbours[static_cast<std::size_t>(marker)]) {
    const std::size_t k = t.Offset(frame, o);
    if (!IsOriginal(t, k)) continue;
    model_points.push_back(*model.offset_m[static_cast<std::size_t>(o)]);
    world_points.push_back(t.positions_m[k]);
  }
  if (model_points.size() < 3) return std::nullopt;
  const std::optional<calib::Similarity> fit =
      calib::AlignPoints(model_points, world_points, /*with_scale=*/false);
  if (!fit) return std::nullopt;
  return fit->rigid;
}

// Buffers reused from gap to gap.
struct FillScratch {
  std::vector<Eigen::Vector3d> model_points, world_points;
  std::vector<double> knot_x;
  std::vector<Eigen::Vector3d> knot_y;
  NaturalSpline spline;
};

// Samples without a source get one from whether they are present.
void SetMissingSources(MarkerTrajectories& t) {
  const std::size_t samples = t.positions_m.size();
  if (!t.source.empty()) return;
  t.source.resize(samples);
  for (std::size_t k = 0; k < samples; ++k) {
    t.source[k] = t.positions_m[k].allFinite() ? SampleSource::kMeasured : SampleSource::kMissing;
  }
}

void MarkFilled(MarkerTrajectories& t, std::size_t k, const Eigen::Vector3d& p) {
  t.positions_m[k] = p;
  t.source[k] = SampleSource::kFilled;
  if (!t.residual_m.empty()) t.residual_m[k] = -1.0f;
  if (!t.camera_mask.empty()) t.camera_mask[k] = 0;
}

// The marker's offset in its segment as the data has it on each side of the
// gap [first, last] (the model's offset may be off by skin and placement),
// averaged over the support frames there; the fill blends the two sides
// across the gap.
std::array<std::optional<Eigen::Vector3d>, 2> EdgeOffsets(const MarkerTrajectories& t,
                                                          const RigidModel& model, int m, int first,
                                                          int last, int support_frames,
                                                          FillScratch& scratch) {
  std::array<std::optional<Eigen::Vector3d>, 2> edge_offset;
  for (int e = 0; e < 2; ++e) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
    for (int i = 0; i < support_frames; ++i) {
      const int f = e == 0 ? first - 1 - i : last + 1 + i;
      if (f < 0 || f >= t.num_frames || !IsOriginal(t, t.Offset(f, m))) break;
      const std::optional<RigidTransform> world_from_segment =
          FitSegment(t, model, m, f, scratch.model_points, scratch.world_points);
      if (!world_from_segment) continue;
      sum += world_from_segment->Inverse() * t.At(f, m);
      ++count;
    }
    if (count > 0) edge_offset[static_cast<std::size_t>(e)] = sum / count;
  }
  if (!edge_offset[0] && edge_offset[1]) edge_offset[0] = edge_offset[1];
  if (!edge_offset[1] && edge_offset[0]) edge_offset[1] = edge_offset[0];
  return edge_offset;
}

// Spline support: up to `support_frames` measured samples on each side of
// the gap [first, last], contiguous with it. False when a side has none.
bool FitSpline(const MarkerTrajectories& t, int m, int first, int last, int support_frames,
               FillScratch& scratch) {
  std::vector<double>& knot_x = scratch.knot_x;
  std::vector<Eigen::Vector3d>& knot_y = scratch.knot_y;
  knot_x.clear();
  knot_y.clear();
  for (int f = first - 1, n = 0; f >= 0 && n < support_frames; --f, ++n) {
    if (!IsOriginal(t, t.Offset(f, m))) break;
    knot_x.push_back(f);
    knot_y.push_back(t.At(f, m));
  }
  std::reverse(knot_x.begin(), knot_x.end());
  std::reverse(knot_y.begin(), knot_y.end());
  const std::size_t before = knot_x.size();
  for (int f = last + 1, n = 0; f < t.num_frames && n < support_frames; ++f, ++n) {
    if (!IsOriginal(t, t.Offset(f, m))) break;
    knot_x.push_back(f);
    knot_y.push_back(t.At(f, m));
  }
  const bool spline_ok = before >= 1 && knot_x.size() > before;
  if (spline_ok) scratch.spline.Fit(knot_x, knot_y);
  return spline_ok;
}

// Fills the gap [first, last] of marker m: from its segment where the
// neighbours place it (`rigid`), else from the spline. False when some frame
// stays empty.
bool FillGap(MarkerTrajectories& t, const RigidModel& model, int m, int first, int last, bool rigid,
             const GapFillOptions& options, FillScratch& scratch, GapFillStats& stats) {
  const int length = last - first + 1;
  std::array<std::optional<Eigen::Vector3d>, 2> edge_offset;
  if (rigid) {
    edge_offset = EdgeOffsets(t, model, m, first, last, options.spline_support_frames, scratch);
  }
  const bool spline_ok = FitSpline(t, m, first, last, options.spline_support_frames, scratch);
  bool all_filled = true;
  for (int f = first; f <= last; ++f) {
    const std::size_t k = t.Offset(f, m);
    if (rigid) {
      const std::optional<RigidTransform> world_from_segment =
          FitSegment(t, model, m, f, scratch.model_points, scratch.world_points);
      if (world_from_segment) {
        const double w = static_cast<double>(f - first + 1) / (length + 1);
        const Eigen::Vector3d offset =
            edge_offset[0] ? Eigen::Vector3d((1.0 - w) * *edge_offset[0] + w * *edge_offset[1])
                           : *model.offset_m[static_cast<std::size_t>(m)];
        MarkFilled(t, k, *world_from_segment * offset);
        ++stats.filled_rigid;
        continue;
      }
    }
    if (spline_ok) {
      MarkFilled(t, k, scratch.spline(f));
      ++stats.filled_spline;
    } else {
      all_filled = false;
    }
  }
  return all_filled;
}

}  // namespace

Status ValidateGapFillOptions(const GapFillOptions& options) {
  if (options.max_gap_frames < 1) {
    return InvalidArgumentError("GapFillOptions.max_gap_frames must be at least 1");
  }
  if (options.spline_support_frames < 1) {
    return InvalidArgumentError("GapFillOptions.spline_support_frames must be at least 1");
  }
  return Status::Ok();
}

Result<GapFillStats> FillGaps(MarkerTrajectories& t, const MarkerSet* set,
                              const GapFillOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateGapFillOptions(options));
  MOCAP_RETURN_IF_ERROR(ValidateTrajectories(t));
  if (set != nullptr) MOCAP_RETURN_IF_ERROR(ValidateMarkerSet(*set));
  SetMissingSources(t);
  const RigidModel model = MakeRigidModel(t, options.rigid_neighbours ? set : nullptr);

  GapFillStats stats;
  FillScratch scratch;
  for (int m = 0; m < t.num_markers(); ++m) {
    const bool rigid = options.rigid_neighbours &&
                       model.offset_m[static_cast<std::size_t>(m)].has_value() &&
                       model.neighbours[static_cast<std::size_t>(m)].size() >= 3;
    int frame = 0;
    while (frame < t.num_frames) {
      if (t.Present(frame, m)) {
        ++frame;
        continue;
      }
      const int first = frame;  // gap [first, last]
      while (frame < t.num_frames && !t.Present(frame, m)) ++frame;
      const int last = frame - 1;
      const int length = last - first + 1;
      if (first == 0 || last == t.num_frames - 1 || length > options.max_gap_frames) {
        ++stats.gaps_left;
        continue;
      }
      if (!FillGap(t, model, m, first, last, rigid, options, scratch, stats)) ++stats.gaps_left;
    }
  }
  return stats;
}

namespace {

// Second-order Butterworth low-pass section (bilinear transform, prewarped),
// transposed direct form II.
struct Biquad {
  double b0, b1, b2, a1, a2;
};

Biquad ButterworthLowPass(double cutoff_hz, double rate_hz) {
  // Forward-backward filtering squares the magnitude response; the per-pass
  // cutoff is raised so the combined response is -3 dB at cutoff_hz
  // (Winter's correction, (2^(1/2) - 1)^(1/4) = 0.802 for two passes).
  const double correction = std::pow(std::sqrt(2.0) - 1.0, 0.25);
  const double k = std::tan(kPi * cutoff_hz / rate_hz) / correction;
  const double k2 = k * k;
  const double norm = 1.0 / (1.0 + std::sqrt(2.0) * k + k2);
  Biquad q;
  q.b0 = k2 * norm;
  q.b1 = 2.0 * q.b0;
  q.b2 = q.b0;
  q.a1 = 2.0 * (k2 - 1.0) * norm;
  q.a2 = (1.0 - std::sqrt(2.0) * k + k2) * norm;
  return q;
}

// Filters `x` in place, starting from the steady state of its first value
// (so a constant signal passes unchanged, with no start-up transient).
void FilterPass(const Biquad& q, std::vector<double>& x) {
  if (x.empty()) return;
  double z2 = (q.b2 - q.a2) * x[0];
  double z1 = (q.b1 - q.a1) * x[0] + z2;
  for (double& v : x) {
    const double in = v;
    const double out = q.b0 * in + z1;
    z1 = q.b1 * in - q.a1 * out + z2;
    z2 = q.b2 * in - q.a2 * out;
    v = out;
  }
}

}  // namespace

Status LowPassFilter(MarkerTrajectories& t, double cutoff_hz) {
  MOCAP_RETURN_IF_ERROR(ValidateTrajectories(t));
  if (!(cutoff_hz > 0.0) || !(cutoff_hz < 0.5 * t.frame_rate_hz)) {
    return InvalidArgumentError("low-pass cutoff " + std::to_string(cutoff_hz) +
                                " Hz must be in (0, " + std::to_string(0.5 * t.frame_rate_hz) +
                                ") Hz (half the frame rate)");
  }
  const Biquad q = ButterworthLowPass(cutoff_hz, t.frame_rate_hz);
  // A run shorter than one period of the cutoff has nothing to smooth at
  // that frequency, and the edge extension would dominate it.
  const int min_run = static_cast<int>(std::ceil(t.frame_rate_hz / cutoff_hz));
  std::vector<double> buffer;
  for (int m = 0; m < t.num_markers(); ++m) {
    int frame = 0;
    while (frame < t.num_frames) {
      if (!t.Present(frame, m)) {
        ++frame;
        continue;
      }
      const int first = frame;
      while (frame < t.num_frames && t.Present(frame, m)) ++frame;
      const int n = frame - first;
      if (n < min_run) continue;
      // Odd extension at both ends (as filtfilt pads) keeps the level and
      // slope at the edges, so the ends are not pulled towards zero.
      const int pad = std::min(n - 1, min_run);
      for (int axis = 0; axis < 3; ++axis) {
        buffer.assign(static_cast<std::size_t>(n + 2 * pad), 0.0);
        const auto value = [&](int i) { return t.At(first + i, m)(axis); };
        for (int i = 0; i < n; ++i) buffer[static_cast<std::size_t>(pad + i)] = value(i);
        for (int i = 1; i <= pad; ++i) {
          buffer[static_cast<std::size_t>(pad - i)] = 2.0 * value(0) - value(i);
          buffer[static_cast<std::size_t>(pad + n - 1 + i)] = 2.0 * value(n - 1) - value(n - 1 - i);
        }
        FilterPass(q, buffer);
        std::reverse(buffer.begin(), buffer.end());
        FilterPass(q, buffer);
        std::reverse(buffer.begin(), buffer.end());
        for (int i = 0; i < n; ++i)
          t.At(first + i, m)(axis) = buffer[static_cast<std::size_t>(pad + i)];
      }
    }
  }
  return Status::Ok();
}

}  // namespace mocap::reconstruct
