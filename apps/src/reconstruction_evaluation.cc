#include "reconstruction_evaluation.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mocap/core/htr.h"

namespace mocap::apps {
namespace {

namespace fs = std::filesystem;
using reconstruct::MarkerTrajectories;
using reconstruct::SampleSource;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A small CSV with a header, columns found by name; errors name file:line.
class CsvFile {
 public:
  static Result<CsvFile> Open(const fs::path& path, const std::vector<std::string>& columns) {
    CsvFile csv;
    csv.name_ = path.string();
    csv.in_.open(path);
    if (!csv.in_) return NotFoundError(csv.name_ + ": cannot open (not a simulated take?)");
    std::string header;
    if (!std::getline(csv.in_, header)) return ParseError(csv.name_, 1, "empty file");
    csv.line_ = 1;
    const std::vector<std::string> names = Split(header);
    for (const std::string& column : columns) {
      const auto it = std::find(names.begin(), names.end(), column);
      if (it == names.end()) return ParseError(csv.name_, 1, "no column '" + column + "'");
      csv.index_.push_back(static_cast<std::size_t>(it - names.begin()));
    }
    return csv;
  }
  // Next row's wanted fields in the order asked for; false at the end.
  Result<bool> Next(std::vector<std::string>& fields) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      const std::vector<std::string> all = Split(line);
      fields.clear();
      for (std::size_t i : index_) {
        if (i >= all.size()) return ParseError(name_, line_, "too few fields");
        fields.push_back(all[i]);
      }
      return true;
    }
    return false;
  }
  Result<double> Number(const std::string& text) const {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value)) {
      return ParseError(name_, line_, "'" + text + "' is not a number");
    }
    return value;
  }

 private:
  static std::vector<std::string> Split(const std::string& line) {
    std::vector<std::string> out;
    std::stringstream row(line);
    for (std::string field; std::getline(row, field, ',');) out.push_back(field);
    return out;
  }
  std::string name_;
  std::ifstream in_;
  int line_ = 0;
  std::vector<std::size_t> index_;
};

struct Truth {
  std::vector<std::string> names;
  std::vector<double> times_s;                 // per truth frame
  std::vector<Eigen::Vector3d> positions_m;    // [frame * names + marker], NaN absent
  std::vector<std::uint8_t> cameras;           // cameras seeing it, same layout
  int num_frames() const { return static_cast<int>(times_s.size()); }
  const Eigen::Vector3d& At(int f, int m) const {
    return positions_m[static_cast<std::size_t>(f) * names.size() + static_cast<std::size_t>(m)];
  }
};

Result<Truth> ReadTruth(const fs::path& take) {
  Truth truth;
  std::unordered_map<std::string, int> marker_index;
  std::map<std::int64_t, std::vector<std::pair<int, Eigen::Vector3d>>> rows;
  std::map<std::int64_t, double> times;
  {
    auto csv = CsvFile::Open(take / "markers.csv", {"frame", "time_s", "marker", "x_m", "y_m", "z_m"});
    if (!csv.ok()) return csv.status();
    std::vector<std::string> f;
    for (;;) {
      auto more = csv.value().Next(f);
      if (!more.ok()) return more.status();
      if (!more.value()) break;
      double v[5];
      const std::string* text[5] = {&f[0], &f[1], &f[3], &f[4], &f[5]};
      for (int i = 0; i < 5; ++i) {
        auto number = csv.value().Number(*text[i]);
        if (!number.ok()) return number.status();
        v[i] = number.value();
      }
      auto [it, added] = marker_index.emplace(f[2], static_cast<int>(truth.names.size()));
      if (added) truth.names.push_back(f[2]);
      const auto frame = static_cast<std::int64_t>(v[0]);
      rows[frame].emplace_back(it->second, Eigen::Vector3d(v[2], v[3], v[4]));
      times[frame] = v[1];
    }
  }
  if (rows.empty()) return NotFoundError((take / "markers.csv").string() + ": no truth rows");
  const std::int64_t first = rows.begin()->first;
  const std::int64_t last = rows.rbegin()->first;
  if (first != 0 || last > 10'000'000) {
    return ParseError((take / "markers.csv").string(), 0, "frames must run from 0");
  }
  const auto frames = static_cast<std::size_t>(last + 1);
  truth.times_s.assign(frames, kNaN);
  truth.positions_m.assign(frames * truth.names.size(), Eigen::Vector3d::Constant(kNaN));
  truth.cameras.assign(frames * truth.names.size(), 0);
  for (const auto& [frame, markers] : rows) {
    truth.times_s[static_cast<std::size_t>(frame)] = times[frame];
    for (const auto& [m, p] : markers) {
      truth.positions_m[static_cast<std::size_t>(frame) * truth.names.size() +
                        static_cast<std::size_t>(m)] = p;
    }
  }
  // Frames without any marker (all hidden? never: markers.csv lists all
  // existing markers) keep NaN times; fill them from the neighbours' rate.
  const double t0 = truth.times_s.front();
  const double rate = frames > 1 ? (frames - 1) / (truth.times_s.back() - t0) : 1.0;
  for (std::size_t f = 0; f < frames; ++f) {
    if (!std::isfinite(truth.times_s[f])) truth.times_s[f] = t0 + static_cast<double>(f) / rate;
  }
  {
    auto csv = CsvFile::Open(take / "truth_2d.csv", {"mid_exposure_host_s", "marker"});
    if (!csv.ok()) return csv.status();
    std::vector<std::string> f;
    for (;;) {
      auto more = csv.value().Next(f);
      if (!more.ok()) return more.status();
      if (!more.value()) break;
      auto time = csv.value().Number(f[0]);
      if (!time.ok()) return time.status();
      const auto it = marker_index.find(f[1]);
      if (it == marker_index.end()) continue;
      const auto frame = std::llround((time.value() - t0) * rate);
      if (frame < 0 || frame >= static_cast<std::int64_t>(frames)) continue;
      std::uint8_t& count = truth.cameras[static_cast<std::size_t>(frame) * truth.names.size() +
                                          static_cast<std::size_t>(it->second)];
      if (count < 255) ++count;
    }
  }
  return truth;
}

// Truth of marker m at fractional frame x (Catmull-Rom between frames, so
// the interpolation error is far below the reconstruction's).
Eigen::Vector3d TruthAt(const Truth& truth, int m, double x) {
  const int f = static_cast<int>(std::floor(x));
  const double u = x - f;
  if (f < 0 || f >= truth.num_frames()) return Eigen::Vector3d::Constant(kNaN);
  if (u < 1e-9) return truth.At(f, m);
  if (f + 1 >= truth.num_frames()) return Eigen::Vector3d::Constant(kNaN);
  const Eigen::Vector3d p1 = truth.At(f, m);
  const Eigen::Vector3d p2 = truth.At(f + 1, m);
  const Eigen::Vector3d p0 = f > 0 && truth.At(f - 1, m).allFinite() ? truth.At(f - 1, m) : p1;
  const Eigen::Vector3d p3 =
      f + 2 < truth.num_frames() && truth.At(f + 2, m).allFinite() ? truth.At(f + 2, m) : p2;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * u + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u * u +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * u * u * u);
}

// What the take's take.json says of its cameras' timing.
struct TakeTiming {
  double exposure_s = 0.0;    // 0 when it does not say
  bool free_running = false;  // cameras not triggered: sets at a phase of their own
};
TakeTiming ReadTakeTiming(const fs::path& take) {
  TakeTiming out;
  std::ifstream in(take / "take.json");
  if (!in) return out;
  const auto json = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.contains("timing") || !json["timing"].is_object()) return out;
  const auto& timing = json["timing"];
  if (timing.contains("exposure_us") && timing["exposure_us"].is_number()) {
    out.exposure_s = timing["exposure_us"].get<double>() * 1e-6;
  }
  out.free_running = timing.contains("sync") && timing["sync"] == "free";
  return out;
}

// The sub-frame shift in [-1, 1] frames (0.01 steps, then 0.001) of the truth
// against the result's rows at whole-frame `offset` with the smallest median
// error of the labelled markers over `sample_rows`.
double FitSubFrame(const Truth& truth, const MarkerTrajectories& result,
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

}  // namespace

Result<ReconstructionEvaluation> EvaluateReconstruction(const fs::path& take,
                                                        const MarkerTrajectories& result,
                                                        const Motion* motion,
                                                        const EvaluationOptions& options) {
  auto loaded = ReadTruth(take);
  if (!loaded.ok()) return loaded.status();
  const Truth& truth = loaded.value();
  if (truth.num_frames() < 2) return InvalidArgumentError("the take's truth has under two frames");
  const double truth_rate =
      (truth.num_frames() - 1) / (truth.times_s.back() - truth.times_s.front());
  if (std::abs(truth_rate - result.frame_rate_hz) > 1e-3 * truth_rate) {
    return InvalidArgumentError(fmt::format(
        "the result is at {:g} Hz, the take's truth at {:g} Hz", result.frame_rate_hz, truth_rate));
  }
  // Result markers by truth marker.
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

  // Time alignment: the whole-frame offset with the smallest median error
  // over a sample of rows (capture takes count time from their own start).
  const int rows = result.num_frames;
  std::vector<int> sample_rows;
  for (int r = 0; r < rows; r += std::max(1, rows / 60)) sample_rows.push_back(r);
  int best_offset = 0;
  double best_median = std::numeric_limits<double>::infinity();
  std::vector<double> distances;
  const int guess = static_cast<int>(std::lround(
      (result.TimeS(0) - truth.times_s.front()) * truth_rate));
  for (int delta = -options.max_offset_frames; delta <= options.max_offset_frames; ++delta) {
    const int offset = guess + delta;
    distances.clear();
    for (int r : sample_rows) {
      const int f = r + offset;
      if (f < 0 || f >= truth.num_frames()) continue;
      for (int m = 0; m < result.num_markers(); ++m) {
        const int t = truth_of[static_cast<std::size_t>(m)];
        if (t < 0 || !result.Present(r, m) || !truth.At(f, t).allFinite()) continue;
        distances.push_back((result.At(r, m) - truth.At(f, t)).norm());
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
  // Sub-frame part (free-running sets sit between the truth's trigger
  // instants): the result's times against the truth's at the offset.
  // When the result counts time as the truth does (takes made by `mocap
  // simulate`), its rows may sit between the truth's frames.
  // Set times are exposure starts; the detections (blob centroids over the
  // exposure) show the markers at mid-exposure, where the truth is.
  const TakeTiming timing = ReadTakeTiming(take);
  const double fraction =
      (result.TimeS(0) + 0.5 * timing.exposure_s - truth.times_s.front()) * truth_rate;
  double sub_frame = 0.0;
  if (timing.free_running) {
    // Free-running sets sit at a phase of their own (the synchroniser takes
    // it from the first frame) which a result's times cannot be trusted to
    // carry (a capture take counts from its own session start, C3D keeps
    // whole frame numbers): measure that one constant, as the whole-frame
    // offset is measured. Triggered sets are at the truth's instants.
    std::vector<int> fit_rows;
    for (int r = 0; r < rows; r += std::max(1, rows / 1000)) fit_rows.push_back(r);
    sub_frame = FitSubFrame(truth, result, truth_of, fit_rows, best_offset);
  } else if (std::lround(fraction) == best_offset) {
    sub_frame = fraction - best_offset;
  }

  ReconstructionEvaluation eval;
  eval.frame_offset = best_offset;
  std::vector<std::uint8_t> reconstructed(truth.positions_m.size(), 0);
  std::vector<double> errors, single_errors, filled_errors;
  for (int r = 0; r < rows; ++r) {
    const int f = r + best_offset;
    if (f < 0 || f >= truth.num_frames()) continue;
    const double x = f + sub_frame;
    // A row whose instant falls outside the truth (the first or last, after
    // a sub-frame shift) has nothing to be compared with.
    if (x < 0.0 || x > truth.num_frames() - 1) continue;
    for (int m = 0; m < result.num_markers(); ++m) {
      if (!result.Present(r, m)) continue;
      const Eigen::Vector3d& p = result.At(r, m);
      int nearest = -1;
      double nearest_m = std::numeric_limits<double>::infinity();
      for (int t = 0; t < static_cast<int>(truth.names.size()); ++t) {
        const Eigen::Vector3d q = TruthAt(truth, t, x);
        if (!q.allFinite()) continue;
        const double d = (p - q).norm();
        if (d < nearest_m) {
          nearest_m = d;
          nearest = t;
        }
      }
      const SampleSource source = SourceOf(result, r, m);
      if (nearest < 0 || nearest_m > options.ghost_distance_m) {
        if (source != SampleSource::kFilled) ++eval.ghosts;
        continue;
      }
      if (source == SampleSource::kFilled) {
        ++eval.filled;
        filled_errors.push_back(nearest_m);
        continue;
      }
      ++eval.measured;
      if (nearest == truth_of[static_cast<std::size_t>(m)]) ++eval.correctly_labelled;
      reconstructed[static_cast<std::size_t>(f) * truth.names.size() +
                    static_cast<std::size_t>(nearest)] = 1;
      if (source == SampleSource::kSingleRay) {
        ++eval.single_ray;
        single_errors.push_back(nearest_m);
      } else {
        errors.push_back(nearest_m);
      }
    }
  }
  const int first_f = std::max(0, best_offset);
  const int last_f = std::min(truth.num_frames(), rows + best_offset);
  for (int f = first_f; f < last_f; ++f) {
    for (std::size_t t = 0; t < truth.names.size(); ++t) {
      const std::size_t k = static_cast<std::size_t>(f) * truth.names.size() + t;
      if (truth.cameras[k] < 2) continue;
      ++eval.visible_samples;
      eval.reconstructed_samples += reconstructed[k];
    }
  }
  eval.rms_error_mm = 1e3 * Rms(errors);
  if (!errors.empty()) {
    std::sort(errors.begin(), errors.end());
    eval.p95_error_mm = 1e3 * errors[static_cast<std::size_t>(0.95 * (errors.size() - 1))];
    eval.max_error_mm = 1e3 * errors.back();
  }
  eval.single_ray_rms_mm = 1e3 * Rms(single_errors);
  eval.filled_rms_mm = 1e3 * Rms(filled_errors);

  if (motion != nullptr && fs::exists(take / "motion.htr")) {
    auto true_motion = ReadHtr(take / "motion.htr");
    if (!true_motion.ok()) return true_motion.status();
    // motion.htr frame 0 is at time 0 of the take (the routine's start).
    const double solved_first_time_s = truth.times_s.front() + (best_offset + sub_frame) / truth_rate;
    auto angles = reconstruct::CompareJointAngles(*motion, solved_first_time_s,
                                                  true_motion.value().motion, 0.0);
    if (!angles.ok()) return angles.status().WithContext("joint angles");
    eval.joint_angles = std::move(angles).value();
  }
  return eval;
}

}  // namespace mocap::apps
