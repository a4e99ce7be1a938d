#include "mocap/reconstruct/marker_trajectories.h"

#include <cmath>
#include <limits>
#include <unordered_set>

namespace mocap::reconstruct {

int MarkerTrajectories::FindMarker(const std::string& name) const {
  for (int m = 0; m < num_markers(); ++m) {
    if (marker_names[static_cast<std::size_t>(m)] == name) return m;
  }
  return -1;
}

MarkerTrajectories MakeEmptyTrajectories(std::vector<std::string> marker_names,
                                         double frame_rate_hz, int num_frames) {
  MarkerTrajectories t;
  t.marker_names = std::move(marker_names);
  t.frame_rate_hz = frame_rate_hz;
  t.num_frames = num_frames;
  t.positions_m.assign(static_cast<std::size_t>(num_frames) * t.marker_names.size(),
                       Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  return t;
}

Status ValidateTrajectories(const MarkerTrajectories& t) {
  if (!(t.frame_rate_hz > 0.0) || !std::isfinite(t.frame_rate_hz)) {
    return InvalidArgumentError("marker trajectories: frame rate must be positive");
  }
  if (t.num_frames < 0) return InvalidArgumentError("marker trajectories: negative frame count");
  std::unordered_set<std::string> seen;
  for (const std::string& name : t.marker_names) {
    if (name.empty()) return InvalidArgumentError("marker trajectories: empty marker name");
    if (!seen.insert(name).second) {
      return InvalidArgumentError("marker trajectories: marker " + name + " appears twice");
    }
  }
  const std::size_t samples = static_cast<std::size_t>(t.num_frames) * t.marker_names.size();
  if (t.positions_m.size() != samples) {
    return InvalidArgumentError("marker trajectories: " + std::to_string(t.positions_m.size()) +
                                " positions for " + std::to_string(samples) + " samples");
  }
  if (!t.residual_m.empty() && t.residual_m.size() != samples) {
    return InvalidArgumentError("marker trajectories: residuals do not match the samples");
  }
  if (!t.camera_mask.empty() && t.camera_mask.size() != samples) {
    return InvalidArgumentError("marker trajectories: camera masks do not match the samples");
  }
  if (!t.source.empty() && t.source.size() != samples) {
    return InvalidArgumentError("marker trajectories: sample sources do not match the samples");
  }
  return Status::Ok();
}

std::vector<std::string> NeverPresentMarkers(const MarkerTrajectories& trajectories) {
  std::vector<std::string> never_seen;
  for (int m = 0; m < trajectories.num_markers(); ++m) {
    bool seen = false;
    for (int f = 0; f < trajectories.num_frames && !seen; ++f) seen = trajectories.Present(f, m);
    if (!seen) never_seen.push_back(trajectories.marker_names[static_cast<std::size_t>(m)]);
  }
  return never_seen;
}

}  // namespace mocap::reconstruct
