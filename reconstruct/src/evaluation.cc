#include "mocap/reconstruct/evaluation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace mocap::reconstruct {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const Eigen::Vector3d& At(const MarkerTruth& truth, int f, int m) {
  return truth
      .positions_m[static_cast<std::size_t>(f) * truth.names.size() + static_cast<std::size_t>(m)];
}

// Truth of marker m at fractional frame x (Catmull-Rom between frames, so
// the interpolation error is far below the reconstruction's).
Eigen::Vector3d TruthAt(const MarkerTruth& truth, int m, double x) {
  const int f = static_cast<int>(std::floor(x));
  const double u = x - f;
  if (f < 0 || f >= truth.num_frames()) return Eigen::Vector3d::Constant(kNaN);
  if (u < 1e-9) return At(truth, f, m);
  if (f + 1 >= truth.num_frames()) return Eigen::Vector3d::Constant(kNaN);
  const Eigen::Vector3d p1 = At(truth, f, m);
  const Eigen::Vector3d p2 = At(truth, f + 1, m);
  const Eigen::Vector3d p0 = f > 0 && At(truth, f - 1, m).allFinite() ? At(truth, f - 1, m) : p1;
  const Eigen::Vector3d p3 =
      f + 2 < truth.num_frames() && At(truth, f + 2, m).allFinite() ? At(truth, f + 2, m) : p2;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * u + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u * u +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * u * u * u);
}

// The sub-frame shift in [-1, 1] frames (0.01 steps, then 0.001) of the truth
// against the result's rows at whole-frame `offset` with the smallest median
// error of the labelled markers over `sample_rows`.
double FitSubFrame(const MarkerTruth& truth, const MarkerTrajectories& result,
                   const std::vector<int>& truth_of, const std::vector<int>& sample_rows,
                   int offset) {
  std::vector<double> distances;
  auto median_at = [&](double shift) {
    distances.clear();
    for (int r : sample_rows) {
      const double x = r + offset + shift;
      for (int m = 0; m < result.num_markers(); ++m) {
        const int t = truth_of[static_cast<std::size_t>(m)];
        if (t < 0 || !result.Present(r, m)) continue;
        const Eigen::Vector3d q = TruthAt(truth, t, x);
        if (q.allFinite()) distances.push_back((result.At(r, m) - q).norm());
      }
    }
    if (distances.size() < 10) return std::numeric_limits<double>::infinity();
    std::nth_element(distances.begin(), distances.begin() + static_cast<long>(distances.size() / 2),
                     distances.end());
    return distances[distances.size() / 2];
  };
  double best = 0.0, best_median = median_at(0.0);
  for (const double step : {0.01, 0.001}) {
    const double centre = best;
    const double span = step == 0.01 ? 1.0 : 0.01;
    for (double shift = centre - span; shift <= centre + span + 1e-12; shift += step) {
      const double median = median_at(shift);
      if (median < best_median) {
        best_median = median;
        best = shift;
      }
    }
  }
  return best;
}

// How a sample was made: the trajectories' own flags, else what a C3D file
// keeps (residual 0 with no camera = computed, e.g. gap-filled; one camera
// bit = a single ray); a TRC keeps nothing, so its samples count as measured.
SampleSource SourceOf(const MarkerTrajectories& t, int frame, int marker) {
  const std::size_t k = t.Offset(frame, marker);
  if (!t.source.empty()) return t.source[k];
  if (t.camera_mask.empty() || t.residual_m.empty()) return SampleSource::kMeasured;
  const unsigned mask = t.camera_mask[k];
  if (mask == 0 && t.residual_m[k] == 0.0f) return SampleSource::kFilled;
  if (mask != 0 && (mask & (mask - 1)) == 0) return SampleSource::kSingleRay;
  return SampleSource::kMeasured;
}

double Rms(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double sum = 0.0;
  for (double x : v) sum += x * x;
  return std::sqrt(sum / static_cast<double>(v.size()));
}

// The truth's frame rate, once the truth is whole and at the result's rate.
Result<double> TruthRate(const MarkerTruth& truth, const MarkerTrajectories& result) {
  if (truth.views.size() != truth.positions_m.size() ||
      truth.positions_m.size() != truth.frame_times_s.size() * truth.names.size()) {
    return InvalidArgumentError(
        "the truth's positions and views do not match its frames and markers");
  }
  if (truth.num_frames() < 2) return InvalidArgumentError("the take's truth has under two frames");
  const double truth_rate =
      (truth.num_frames() - 1) / (truth.frame_times_s.back() - truth.frame_times_s.front());
  if (std::abs(truth_rate - result.frame_rate_hz) > 1e-3 * truth_rate) {
    return InvalidArgumentError(fmt::format("the result is at {:g} Hz, the take's truth at {:g} Hz",
                                            result.frame_rate_hz, truth_rate));
  }
  return truth_rate;
}

// The truth marker of each result marker by name (-1: none).
Result<std::vector<int>> TruthOfResultMarkers(const MarkerTruth& truth,
                                              const MarkerTrajectories& result) {
  std::vector<int> truth_of(static_cast<std::size_t>(result.num_markers()), -1);
  int matched_names = 0;
  for (int m = 0; m < result.num_markers(); ++m) {
    const auto it = std::find(truth.names.begin(), truth.names.end(),
                              result.marker_names[static_cast<std::size_t>(m)]);
    if (it != truth.names.end()) {
      truth_of[static_cast<std::size_t>(m)] = static_cast<int>(it - truth.names.begin());
      ++matched_names;
    }
  }
  if (matched_names == 0) {
    return InvalidArgumentError("no marker of the result is named as in the take's truth");
  }
  return truth_of;
}

// Time alignment: the whole-frame offset with the smallest median error
// over a sample of rows (capture takes count time from their own start).
Result<int> BestFrameOffset(const MarkerTruth& truth, const MarkerTrajectories& result,
                            const std::vector<int>& truth_of, double truth_rate,
                            int max_offset_frames) {
  const int rows = result.num_frames;
  std::vector<int> sample_rows;
  for (int r = 0; r < rows; r += std::max(1, rows / 60)) sample_rows.push_back(r);
  int best_offset = 0;
  double best_median = std::numeric_limits<double>::infinity();
  std::vector<double> distances;
  const int guess =
      static_cast<int>(std::lround((result.TimeS(0) - truth.frame_times_s.front()) * truth_rate));
  for (int delta = -max_offset_frames; delta <= max_offset_frames; ++delta) {
    const int offset = guess + delta;
    distances.clear();
    for (int r : sample_rows) {
      const int f = r + offset;
      if (f < 0 || f >= truth.num_frames()) continue;
      for (int m = 0; m < result.num_markers(); ++m) {
        const int t = truth_of[static_cast<std::size_t>(m)];
        if (t < 0 || !result.Present(r, m) || !At(truth, f, t).allFinite()) continue;
        distances.push_back((result.At(r, m) - At(truth, f, t)).norm());
      }
    }
    if (distances.size() < 10) continue;
    std::nth_element(distances.begin(), distances.begin() + static_cast<long>(distances.size() / 2),
                     distances.end());
    const double median = distances[distances.size() / 2];
    if (median < best_median) {
      best_median = median;
      best_offset = offset;
    }
  }
  if (!std::isfinite(best_median)) {
    return InvalidArgumentError("the result and the take's truth do not overlap in time");
  }
  return best_offset;
}

// Sub-frame part (free-running sets sit between the truth's trigger
// instants): the result's times against the truth's at the offset.
double SubFrameShift(const MarkerTruth& truth, const MarkerTrajectories& result,
                     const std::vector<int>& truth_of, double truth_rate, int best_offset) {
  // When the result counts time as the truth does (takes made by `mocap
  // simulate`), its rows may sit between the truth's frames.
  // Set times are exposure starts; the detections (blob centroids over the
  // exposure) show the markers at mid-exposure, where the truth is.
  const double fraction =
      (result.TimeS(0) + 0.5 * truth.exposure_s - truth.frame_times_s.front()) * truth_rate;
  if (truth.free_running) {
    // Free-running sets sit at a phase of their own (the synchroniser takes
    // it from the first frame) which a result's times cannot be trusted to
    // carry (a capture take counts from its own session start, C3D keeps
    // whole frame numbers): measure that one constant, as the whole-frame
    // offset is measured. Triggered sets are at the truth's instants.
    const int rows = result.num_frames;
    std::vector<int> fit_rows;
    for (int r = 0; r < rows; r += std::max(1, rows / 1000)) fit_rows.push_back(r);
    return FitSubFrame(truth, result, truth_of, fit_rows, best_offset);
  }
  if (std::lround(fraction) == best_offset) return fraction - best_offset;
  return 0.0;
}

// The truth marker nearest `p` at fractional frame x (-1: none), and its
// distance in metres.
int NearestTruth(const MarkerTruth& truth, const Eigen::Vector3d& p, double x, double* nearest_m) {
  int nearest = -1;
  *nearest_m = std::numeric_limits<double>::infinity();
  for (int t = 0; t < static_cast<int>(truth.names.size()); ++t) {
    const Eigen::Vector3d q = TruthAt(truth, t, x);
    if (!q.allFinite()) continue;
    const double d = (p - q).norm();
    if (d < *nearest_m) {
      *nearest_m = d;
      nearest = t;
    }
  }
  return nearest;
}

// The errors (metres) of the result's samples against the truth, by source.
struct SampleErrors {
  std::vector<double> measured, single_ray, filled;
  std::vector<std::uint8_t> reconstructed;  // per truth sample: 1 when found
};

// Each present sample against its nearest truth marker: counts into `eval`.
SampleErrors CompareSamples(const MarkerTruth& truth, const MarkerTrajectories& result,
                            const std::vector<int>& truth_of, int best_offset, double sub_frame,
                            double ghost_distance_m, ReconstructionEvaluation* eval) {
  SampleErrors errors;
  errors.reconstructed.assign(truth.positions_m.size(), 0);
  for (int r = 0; r < result.num_frames; ++r) {
    const int f = r + best_offset;
    if (f < 0 || f >= truth.num_frames()) continue;
    const double x = f + sub_frame;
    // A row whose instant falls outside the truth (the first or last, after
    // a sub-frame shift) has nothing to be compared with.
    if (x < 0.0 || x > truth.num_frames() - 1) continue;
    for (int m = 0; m < result.num_markers(); ++m) {
      if (!result.Present(r, m)) continue;
      double nearest_m = 0.0;
      const int nearest = NearestTruth(truth, result.At(r, m), x, &nearest_m);
      const SampleSource source = SourceOf(result, r, m);
      if (nearest < 0 || nearest_m > ghost_distance_m) {
        if (source != SampleSource::kFilled) ++eval->ghosts;
        continue;
      }
      if (source == SampleSource::kFilled) {
        ++eval->filled;
        errors.filled.push_back(nearest_m);
        continue;
      }
      ++eval->measured;
      if (nearest == truth_of[static_cast<std::size_t>(m)]) ++eval->correctly_labelled;
      errors.reconstructed[static_cast<std::size_t>(f) * truth.names.size() +
                           static_cast<std::size_t>(nearest)] = 1;
      if (source == SampleSource::kSingleRay) {
        ++eval->single_ray;
        errors.single_ray.push_back(nearest_m);
      } else {
        errors.measured.push_back(nearest_m);
      }
    }
  }
  return errors;
}

// Truth samples seen by two cameras or more over the result's frames, and
// how many of them were reconstructed.
void CountCoverage(const MarkerTruth& truth, int rows, int best_offset,
                   const std::vector<std::uint8_t>& reconstructed, ReconstructionEvaluation* eval) {
  const int first_f = std::max(0, best_offset);
  const int last_f = std::min(truth.num_frames(), rows + best_offset);
  for (int f = first_f; f < last_f; ++f) {
    for (std::size_t t = 0; t < truth.names.size(); ++t) {
      const std::size_t k = static_cast<std::size_t>(f) * truth.names.size() + t;
      if (truth.views[k] < 2) continue;
      ++eval->visible_samples;
      eval->reconstructed_samples += reconstructed[k];
    }
  }
}

void SummariseErrors(SampleErrors& errors, ReconstructionEvaluation* eval) {
  std::vector<double>& measured = errors.measured;
  eval->rms_error_mm = 1e3 * Rms(measured);
  if (!measured.empty()) {
    std::sort(measured.begin(), measured.end());
    eval->p95_error_mm = 1e3 * measured[static_cast<std::size_t>(0.95 * (measured.size() - 1))];
    eval->max_error_mm = 1e3 * measured.back();
  }
  eval->single_ray_rms_mm = 1e3 * Rms(errors.single_ray);
  eval->filled_rms_mm = 1e3 * Rms(errors.filled);
}

}  // namespace

Result<ReconstructionEvaluation> EvaluateReconstruction(const MarkerTruth& truth,
                                                        const MarkerTrajectories& result,
                                                        const Motion* solved,
                                                        const Motion* true_motion,
                                                        const EvaluationOptions& options) {
  MOCAP_ASSIGN_OR_RETURN(const double truth_rate, TruthRate(truth, result));
  MOCAP_ASSIGN_OR_RETURN(const std::vector<int> truth_of, TruthOfResultMarkers(truth, result));
  MOCAP_ASSIGN_OR_RETURN(const int best_offset, BestFrameOffset(truth, result, truth_of, truth_rate,
                                                                options.max_offset_frames));
  const double sub_frame = SubFrameShift(truth, result, truth_of, truth_rate, best_offset);

  ReconstructionEvaluation eval;
  eval.frame_offset = best_offset;
  SampleErrors errors = CompareSamples(truth, result, truth_of, best_offset, sub_frame,
                                       options.ghost_distance_m, &eval);
  CountCoverage(truth, result.num_frames, best_offset, errors.reconstructed, &eval);
  SummariseErrors(errors, &eval);

  if (solved != nullptr && true_motion != nullptr) {
    // The true motion's frame 0 is at time 0 of the take (the routine's start).
    const double solved_first_time_s =
        truth.frame_times_s.front() + (best_offset + sub_frame) / truth_rate;
    auto angles = CompareJointAngles(*solved, solved_first_time_s, *true_motion, 0.0);
    if (!angles.ok()) return angles.status().WithContext("joint angles");
    eval.joint_angles = std::move(angles).value();
  }
  return eval;
}

}  // namespace mocap::reconstruct
