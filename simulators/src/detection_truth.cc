#include "mocap/simulators/detection_truth.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace mocap::simulators {

Result<DetectionScore> ScoreDetections(std::span<const capture::FrameSet> sets,
                                       std::span<const CameraId> ids,
                                       const std::filesystem::path& take, double match_px) {
  // The detected camera frames by (camera, sequence); the truth is then
  // streamed past them.
  std::map<std::pair<CameraId, std::int64_t>, const capture::CameraSlot*> detected;
  DetectionScore score;
  for (const capture::FrameSet& set : sets) {
    for (std::size_t c = 0; c < set.cameras.size() && c < ids.size(); ++c) {
      const capture::CameraSlot& slot = set.cameras[c];
      if (!slot.present) continue;
      score.blobs += static_cast<std::int64_t>(slot.detections.blobs.size());
      detected[{ids[c], slot.detections.sequence}] = &slot;
    }
  }
  double sum_sq = 0.0;
  MOCAP_RETURN_IF_ERROR(VisitTruthImagePoints(take, [&](const TruthImagePoint& point) {
    const auto it = detected.find({point.camera, point.sequence});
    if (it == detected.end()) return;
    ++score.markers;
    double best = match_px;
    for (const capture::Blob& blob : it->second->detections.blobs) {
      best = std::min(best, (blob.centroid_px - point.centre_px).norm());
    }
    if (best < match_px) {
      ++score.found;
      sum_sq += best * best;
      score.max_error_px = std::max(score.max_error_px, best);
    }
  }));
  score.rms_error_px = score.found > 0 ? std::sqrt(sum_sq / static_cast<double>(score.found)) : 0.0;
  return score;
}

}  // namespace mocap::simulators
