#include "mocap/simulators/take_detections.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <memory>
#include <thread>

#include "mocap/calib/rig.h"
#include "mocap/capture/pipeline.h"
#include "mocap/capture/recording.h"
#include "mocap/capture/replay_source.h"
#include "mocap/simulators/take_reader.h"

namespace mocap::simulators {

namespace fs = std::filesystem;

Result<std::vector<CameraId>> TakeCameraOrder(const fs::path& take) {
  auto listed = capture::ListReplayCameras(take);
  if (!listed.ok()) return listed.status();
  if (!fs::exists(take / "rig.yaml")) return listed.value();
  auto rig = calib::ReadRig(take / "rig.yaml");
  if (!rig.ok()) return rig.status();
  std::vector<CameraId> ids;
  for (const auto& camera : rig.value().cameras) {
    if (std::find(listed.value().begin(), listed.value().end(), camera.id) !=
        listed.value().end()) {
      ids.push_back(camera.id);
    }
  }
  return ids;
}

Result<TakeDetections> DetectTakeFrames(const fs::path& take,
                                        const capture::DetectorOptions& detector) {
  auto order = TakeCameraOrder(take);
  if (!order.ok()) return order.status();
  TakeDetections out;
  out.cameras = order.value();
  out.source = (take / "frames").string() + " (marker detector)";
  MOCAP_ASSIGN_OR_RETURN(const TakeTiming timing, ReadTakeTiming(take));
  out.frame_rate_hz = timing.frame_rate_hz;

  auto epoch = std::make_shared<capture::SharedEpoch>();
  out.origin = epoch->Get();
  std::vector<std::unique_ptr<capture::FrameSource>> cameras;
  for (std::size_t c = 0; c < out.cameras.size(); ++c) {
    cameras.push_back(std::make_unique<capture::ReplayFrameSource>(
        take, out.cameras[c], static_cast<int>(c), epoch,
        capture::ReplayPacing::kAsFastAsPossible));
  }
  capture::PipelineOptions options;
  options.sync.frame_rate_hz = timing.frame_rate_hz;
  options.sync.mode = timing.sync;
  options.simulated_time = true;
  options.detector = detector;
  std::vector<capture::FrameSet>* sets = &out.sets;
  auto pipeline = capture::CapturePipeline::Create(std::move(cameras), options,
                                                   [sets](const capture::FrameSet& set) {
                                                     sets->push_back(set);
                                                     return Status::Ok();
                                                   });
  if (!pipeline.ok()) return pipeline.status();
  if (Status s = (*pipeline)->Start(); !s.ok()) return s;
  while (!(*pipeline)->finished()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  (*pipeline)->Stop();
  const capture::PipelineStats stats = (*pipeline)->Stats();
  for (std::size_t c = 0; c < stats.cameras.size(); ++c) {
    if (!stats.cameras[c].error.empty()) {
      return IoError("camera " + out.cameras[c].str() + ": " + stats.cameras[c].error);
    }
    // Frames the recording lacks (left out by the encoder, or lost) and
    // frames the detector could not read are the take's damage: counted.
    const std::int64_t missing = c < stats.sync.cameras.size() ? stats.sync.cameras[c].dropped : 0;
    if (missing > 0) {
      out.warnings.push_back(
          fmt::format("{}: camera {}: {} frames missing from the recording (gaps in its "
                      "sequence numbers)",
                      take.string(), out.cameras[c].str(), missing));
    }
    if (stats.cameras[c].detect_errors > 0) {
      out.warnings.push_back(fmt::format("{}: camera {}: {} frames could not be detected",
                                         take.string(), out.cameras[c].str(),
                                         stats.cameras[c].detect_errors));
    }
  }
  return out;
}

Result<TakeDetections> LoadDetectionsCsv(const fs::path& csv, std::span<const CameraId> cameras) {
  TakeDetections out;
  out.cameras.assign(cameras.begin(), cameras.end());
  out.source = csv.string();
  auto sets = capture::ReadDetectionsCsv(csv, cameras, out.origin);
  if (!sets.ok()) return sets.status();
  out.sets = std::move(sets).value();
  MOCAP_ASSIGN_OR_RETURN(const TakeTiming timing, ReadTakeTiming(csv.parent_path()));
  out.frame_rate_hz = timing.frame_rate_hz;
  return out;
}

Result<TakeDetections> LoadTakeDetections(const fs::path& take,
                                          const capture::DetectorOptions& detector) {
  if (fs::exists(take / "detections.bin")) {
    auto reader = capture::RecordingReader::Open(take);
    if (!reader.ok()) return reader.status();
    TakeDetections out;
    for (const auto& camera : (*reader)->session().cameras) out.cameras.push_back(camera.id);
    out.origin = (*reader)->session().start;
    out.source = (take / "detections.bin").string();
    out.frame_rate_hz = (*reader)->session().nominal_rate_hz;
    auto sets = (*reader)->ReadAll();
    if (!sets.ok()) return sets.status();
    out.sets = std::move(sets).value();
    int corrupt = 0, truncated = 0;
    for (const capture::ReadWarning& warning : (*reader)->warnings()) {
      (warning.kind == capture::ReadWarning::Kind::kTruncatedTail ? truncated : corrupt)++;
      out.warnings.push_back(warning.message);
    }
    if (!(*reader)->complete()) {
      out.warnings.push_back(take.string() +
                             ": the take was never closed (the capture was killed or crashed): "
                             "its last frame sets may be missing");
    }
    if (corrupt + truncated > 0) {
      out.warnings.push_back(
          fmt::format("{}: {} damaged chunk(s) skipped, {} cut at the end of the file; "
                      "{} frame sets read",
                      out.source, corrupt, truncated, out.sets.size()));
    }
    return out;
  }
  if (fs::exists(take / "detections.csv")) {
    std::vector<CameraId> ids;
    if (fs::exists(take / "rig.yaml")) {
      auto rig = calib::ReadRig(take / "rig.yaml");
      if (!rig.ok()) return rig.status();
      for (const auto& camera : rig.value().cameras) ids.push_back(camera.id);
    } else {
      return NotFoundError(
          (take / "detections.csv").string() +
          ": the take has no rig.yaml naming its cameras; pass --detections with --intrinsics");
    }
    return LoadDetectionsCsv(take / "detections.csv", ids);
  }
  if (fs::exists(take / "frames.csv")) return DetectTakeFrames(take, detector);
  return NotFoundError(
      take.string() +
      ": no detections.bin, detections.csv or frames.csv: not a take folder with 2-D data");
}

Result<double> TakeRateHz(const TakeDetections& detections) {
  if (detections.frame_rate_hz > 0.0) return detections.frame_rate_hz;
  // No nominal rate recorded: the median spacing of the set instants.
  std::vector<double> periods;
  for (std::size_t i = 1; i < detections.sets.size(); ++i) {
    const auto& a = detections.sets[i - 1];
    const auto& b = detections.sets[i];
    const double dt = std::chrono::duration<double>(b.time - a.time).count();
    if (b.index > a.index && dt > 0) periods.push_back(dt / static_cast<double>(b.index - a.index));
  }
  if (periods.empty())
    return InvalidArgumentError(detections.source + ": cannot tell the frame rate");
  std::nth_element(periods.begin(), periods.begin() + static_cast<long>(periods.size() / 2),
                   periods.end());
  return 1.0 / periods[periods.size() / 2];
}

std::vector<double> SetTimesS(const TakeDetections& detections) {
  std::vector<double> times_s;
  times_s.reserve(detections.sets.size());
  for (const auto& s : detections.sets) {
    times_s.push_back(std::chrono::duration<double>(s.time - detections.origin).count());
  }
  return times_s;
}

Result<std::vector<calib::BlobFrame>> ToBlobFrames(const TakeDetections& detections,
                                                   std::span<const CameraId> rig_ids) {
  std::vector<int> index_of_slot;
  for (const CameraId& id : detections.cameras) {
    auto it = std::find(rig_ids.begin(), rig_ids.end(), id);
    if (it == rig_ids.end()) {
      return FailedPreconditionError(
          "camera " + id.str() + " of " + detections.source +
          " is not in the rig; the rig and the take disagree on cameras");
    }
    index_of_slot.push_back(static_cast<int>(it - rig_ids.begin()));
  }
  std::vector<calib::BlobFrame> frames;
  frames.reserve(detections.sets.size());
  for (const capture::FrameSet& set : detections.sets) {
    calib::BlobFrame frame;
    frame.frame = set.index;
    for (std::size_t c = 0; c < set.cameras.size() && c < index_of_slot.size(); ++c) {
      const capture::CameraSlot& slot = set.cameras[c];
      if (!slot.present) continue;
      calib::CameraBlobs view;
      view.camera = index_of_slot[c];
      view.time_offset_s = slot.skew_s;
      for (const capture::Blob& blob : slot.detections.blobs)
        view.blobs_px.push_back(blob.centroid_px);
      frame.views.push_back(std::move(view));
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace mocap::simulators
