#include "mocap/reconstruct/reconstruction.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

#include "take_checks.h"

namespace mocap::reconstruct {

Status ValidateReconstructionOptions(const ReconstructionOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateTrackerOptions(options.tracker));
  MOCAP_RETURN_IF_ERROR(ValidateLabellingOptions(options.labelling));
  MOCAP_RETURN_IF_ERROR(ValidateGapFillOptions(options.gap_fill));
  MOCAP_RETURN_IF_ERROR(ValidateSkeletonSolveOptions(options.skeleton));
  if (!(options.lowpass_cutoff_hz >= 0.0) || !std::isfinite(options.lowpass_cutoff_hz)) {
    return InvalidArgumentError("ReconstructionOptions.lowpass_cutoff_hz must be >= 0 (0 = off)");
  }
  if (!(options.gate_fraction_of_spacing > 0.0 && options.gate_fraction_of_spacing <= 0.5)) {
    return InvalidArgumentError(
        "ReconstructionOptions.gate_fraction_of_spacing must be in (0, 0.5]");
  }
  return Status::Ok();
}

namespace {

// The tracking gate the marker set allows: neighbouring markers closer than
// twice the gate would take each other's rays.
TrackerOptions TrackerOptionsFor(const MarkerSet& set, const ReconstructionOptions& options) {
  TrackerOptions tracker = options.tracker;
  const double spacing_m = set.SmallestSpacingM();
  if (std::isfinite(spacing_m) && spacing_m > 0.0) {
    tracker.prediction_gate_m =
        std::min(tracker.prediction_gate_m, options.gate_fraction_of_spacing * spacing_m);
  }
  return tracker;
}

}  // namespace

struct RealtimeReconstructor::Impl {
  ReconstructionOptions options;
  MarkerTracker tracker;
  Labeller labeller;
};

RealtimeReconstructor::RealtimeReconstructor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RealtimeReconstructor::RealtimeReconstructor(RealtimeReconstructor&&) noexcept = default;
RealtimeReconstructor& RealtimeReconstructor::operator=(RealtimeReconstructor&&) noexcept = default;
RealtimeReconstructor::~RealtimeReconstructor() = default;

Result<RealtimeReconstructor> RealtimeReconstructor::Create(const calib::Rig& rig,
                                                            const MarkerSet& set,
                                                            const ReconstructionOptions& options) {
  MOCAP_RETURN_IF_ERROR(ValidateReconstructionOptions(options));
  MOCAP_RETURN_IF_ERROR(ValidateMarkerSet(set));
  ReconstructionOptions effective = options;
  effective.tracker = TrackerOptionsFor(set, options);
  auto tracker = MarkerTracker::Create(rig, effective.tracker);
  if (!tracker.ok()) return tracker.status();
  auto labeller = Labeller::Create(set, effective.labelling);
  if (!labeller.ok()) return labeller.status();
  return RealtimeReconstructor(std::make_unique<Impl>(
      Impl{effective, std::move(tracker).value(), std::move(labeller).value()}));
}

void RealtimeReconstructor::Process(const calib::BlobFrame& frame, double time_s,
                                    LabelledFrame& out) {
  out.frame = frame.frame;
  out.time_s = time_s;
  impl_->tracker.Process(frame, time_s, out.points);
  impl_->labeller.Update(frame.frame, out.points, out.labels);
}

const MarkerTracker& RealtimeReconstructor::tracker() const { return impl_->tracker; }
const Labeller& RealtimeReconstructor::labeller() const { return impl_->labeller; }
const ReconstructionOptions& RealtimeReconstructor::options() const { return impl_->options; }

std::string ReconstructionSummary::Report() const {
  std::string text = fmt::format(
      "{} frames, {} points ({} single-ray), {} labelled ({} labelled from their track's later "
      "label), {} unlabelled left out; {} tracks",
      frames, points, single_ray_points, labelled_points, relabelled_points, unlabelled_points,
      tracks);
  text += fmt::format("\ngaps filled: {} from rigid neighbours, {} by spline, {} left open",
                      gap_fill.filled_rigid, gap_fill.filled_spline, gap_fill.gaps_left);
  if (skeleton) text += "\n" + skeleton->BriefReport();
  text += fmt::format("\n{:.2f} s", seconds);
  return text;
}

namespace internal {

Status CheckTake(const calib::Rig& rig, std::span<const calib::BlobFrame> frames,
                 std::span<const double> times_s, double frame_rate_hz) {
  if (frames.size() != times_s.size()) {
    return InvalidArgumentError(
        fmt::format("reconstruction: {} frame sets but {} times", frames.size(), times_s.size()));
  }
  if (frames.empty()) return InvalidArgumentError("reconstruction: the take has no frame sets");
  if (!(frame_rate_hz > 0.0) || !std::isfinite(frame_rate_hz)) {
    return InvalidArgumentError("reconstruction: the frame rate must be positive");
  }
  for (std::size_t i = 1; i < frames.size(); ++i) {
    if (frames[i].frame <= frames[i - 1].frame) {
      return InvalidArgumentError(
          fmt::format("reconstruction: frame sets out of order ({} after {})", frames[i].frame,
                      frames[i - 1].frame));
    }
  }
  for (const calib::BlobFrame& frame : frames) {
    for (const calib::CameraBlobs& view : frame.views) {
      if (view.camera < 0 || view.camera >= static_cast<int>(rig.cameras.size())) {
        return InvalidArgumentError(
            fmt::format("reconstruction: frame set {} has camera index {}, the rig has {} cameras",
                        frame.frame, view.camera, rig.cameras.size()));
      }
    }
  }
  return Status::Ok();
}

}  // namespace internal

namespace {

// A point of the take, with its row, for the offline passes.
struct StoredPoint {
  int row;
  int label;
  TrackedPoint point;
};

// Every point of the take through the real-time tracker and labeller.
std::vector<StoredPoint> TrackTake(RealtimeReconstructor& reconstructor,
                                   std::span<const calib::BlobFrame> frames,
                                   std::span<const double> times_s, std::int64_t first) {
  std::vector<StoredPoint> stored;
  LabelledFrame labelled;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    reconstructor.Process(frames[i], times_s[i], labelled);
    const int row = static_cast<int>(frames[i].frame - first);
    for (std::size_t p = 0; p < labelled.points.size(); ++p) {
      stored.push_back({row, labelled.labels[p], labelled.points[p]});
    }
  }
  return stored;
}

// Labels found later go back to the start of their track, where free.
void RelabelFromTracks(const Labeller& labeller, int rows, std::size_t num_labels,
                       std::vector<StoredPoint>& stored, ReconstructionSummary& summary) {
  std::vector<std::vector<char>> taken(static_cast<std::size_t>(rows),
                                       std::vector<char>(num_labels, 0));
  std::unordered_map<std::int64_t, int> tracks;
  for (const StoredPoint& s : stored) {
    tracks.emplace(s.point.track_id, 0);
    if (s.label >= 0) taken[static_cast<std::size_t>(s.row)][static_cast<std::size_t>(s.label)] = 1;
  }
  summary.tracks = static_cast<std::int64_t>(tracks.size());
  for (StoredPoint& s : stored) {
    if (s.label >= 0) continue;
    const int label = labeller.TrackLabel(s.point.track_id);
    if (label < 0) continue;
    char& used = taken[static_cast<std::size_t>(s.row)][static_cast<std::size_t>(label)];
    if (used) continue;
    used = 1;
    s.label = label;
    ++summary.relabelled_points;
  }
}

// The labelled points as trajectories of the set's markers, one row a frame.
MarkerTrajectories ToTrajectories(const calib::Rig& rig, const MarkerSet& set,
                                  const std::vector<StoredPoint>& stored, int rows,
                                  double frame_rate_hz, double first_time_s,
                                  ReconstructionSummary& summary) {
  std::vector<std::string> names;
  for (const MarkerModel& m : set.markers) names.push_back(m.name);
  MarkerTrajectories out = MakeEmptyTrajectories(std::move(names), frame_rate_hz, rows);
  out.first_time_s = first_time_s;
  out.first_frame_number = 1;
  out.up_axis = rig.up_axis;
  const std::size_t samples = out.positions_m.size();
  out.residual_m.assign(samples, -1.0f);
  out.camera_mask.assign(samples, 0);
  out.source.assign(samples, SampleSource::kMissing);
  for (const StoredPoint& s : stored) {
    if (s.point.source == SampleSource::kSingleRay) ++summary.single_ray_points;
    if (s.label < 0) {
      ++summary.unlabelled_points;
      continue;
    }
    ++summary.labelled_points;
    const std::size_t k = out.Offset(s.row, s.label);
    out.positions_m[k] = s.point.position_in_world_m;
    out.residual_m[k] = static_cast<float>(s.point.residual_m);
    out.camera_mask[k] = static_cast<std::uint8_t>(s.point.camera_mask & 0x7f);
    out.source[k] = s.point.source;
  }
  return out;
}

// Gap filling, low-pass filtering and skeleton solving, as the options say.
Status RunOfflinePasses(const MarkerSet& set, const ReconstructionOptions& options,
                        ReconstructionResult& result, ReconstructionSummary& summary) {
  MarkerTrajectories& out = result.trajectories;
  if (options.fill_gaps) {
    auto filled = FillGaps(out, &set, options.gap_fill);
    if (!filled.ok()) return filled.status();
    summary.gap_fill = filled.value();
    // C3D's mark of a computed (not measured) point: residual 0, no camera.
    for (std::size_t k = 0; k < out.positions_m.size(); ++k) {
      if (out.source[k] == SampleSource::kFilled) {
        out.residual_m[k] = 0.0f;
        out.camera_mask[k] = 0;
      }
    }
  }
  if (options.lowpass_cutoff_hz > 0.0) {
    MOCAP_RETURN_IF_ERROR(LowPassFilter(out, options.lowpass_cutoff_hz));
  }
  if (options.solve_skeleton) {
    SkeletonSolveSummary skeleton;
    auto motion = SolveSkeleton(set, out, options.skeleton, &skeleton);
    if (!motion.ok()) return motion.status().WithContext("skeleton solving");
    result.motion = std::move(motion).value();
    summary.skeleton = skeleton;
  }
  return Status::Ok();
}

}  // namespace

Result<ReconstructionResult> ReconstructTake(const calib::Rig& rig, const MarkerSet& set,
                                             std::span<const calib::BlobFrame> frames,
                                             std::span<const double> times_s, double frame_rate_hz,
                                             const ReconstructionOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  MOCAP_RETURN_IF_ERROR(internal::CheckTake(rig, frames, times_s, frame_rate_hz));
  auto created = RealtimeReconstructor::Create(rig, set, options);
  if (!created.ok()) return created.status();
  RealtimeReconstructor& reconstructor = created.value();

  const std::int64_t first = frames.front().frame;
  const std::int64_t rows64 = frames.back().frame - first + 1;
  if (rows64 > 100'000'000) return InvalidArgumentError("reconstruction: frame range too long");
  const int rows = static_cast<int>(rows64);

  ReconstructionSummary summary;
  std::vector<StoredPoint> stored = TrackTake(reconstructor, frames, times_s, first);
  summary.frames = rows;
  summary.points = static_cast<std::int64_t>(stored.size());
  const Labeller& labeller = reconstructor.labeller();
  RelabelFromTracks(labeller, rows, set.markers.size(), stored, summary);

  ReconstructionResult result;
  result.trajectories =
      ToTrajectories(rig, set, stored, rows, frame_rate_hz, times_s.front(), summary);
  summary.tracker = reconstructor.tracker().stats();
  summary.labelling = labeller.stats();
  MOCAP_RETURN_IF_ERROR(RunOfflinePasses(set, options, result, summary));
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  result.summary = summary;
  return result;
}

}  // namespace mocap::reconstruct
