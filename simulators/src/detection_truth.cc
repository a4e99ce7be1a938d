#include "mocap/simulators/detection_truth.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace mocap::simulators {

DetectionScore ScoreDetections(std::span<const capture::FrameSet> sets,
                               std::span<const CameraId> ids,
                               std::span<const TruthImagePoint> truth, double match_px) {
  std::map<std::pair<CameraId, std::int64_t>, std::vector<Eigen::Vector2d>> centres;
  for (const TruthImagePoint& point : truth)
    centres[{point.camera, point.sequence}].push_back(point.centre_px);
  DetectionScore score;
  double sum_sq = 0.0;
  for (const capture::FrameSet& set : sets) {
    for (std::size_t c = 0; c < set.cameras.size() && c < ids.size(); ++c) {
      const capture::CameraSlot& slot = set.cameras[c];
      if (!slot.present) continue;
      score.blobs += static_cast<std::int64_t>(slot.detections.blobs.size());
      const auto it = centres.find({ids[c], slot.detections.sequence});
      if (it == centres.end()) continue;
      for (const Eigen::Vector2d& centre : it->second) {
        ++score.markers;
        double best = match_px;
        for (const capture::Blob& blob : slot.detections.blobs)
          best = std::min(best, (blob.centroid_px - centre).norm());
        if (best < match_px) {
          ++score.found;
          sum_sq += best * best;
          score.max_error_px = std::max(score.max_error_px, best);
        }
      }
    }
  }
  score.rms_error_px = score.found > 0 ? std::sqrt(sum_sq / static_cast<double>(score.found)) : 0.0;
  return score;
}

}  // namespace mocap::simulators
