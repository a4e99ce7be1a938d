#include "mocap/simulators/scene.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace mocap::simulators {

void SceneTrack::SnapshotAt(double time_s, SceneSnapshot& out) const {
  const int markers = num_markers();
  out.marker_in_world_m.resize(markers);
  out.capsules.resize(num_capsules);
  if (num_samples == 0) {
    std::fill(out.marker_in_world_m.begin(), out.marker_in_world_m.end(),
              Eigen::Vector3d::Constant(std::nan("")));
    return;
  }
  const double position = std::clamp(time_s * sample_rate_hz, 0.0, double(num_samples - 1));
  const int s0 = std::min(static_cast<int>(std::floor(position)), num_samples - 1);
  const int s1 = std::min(s0 + 1, num_samples - 1);
  const double w = position - s0;
  for (int m = 0; m < markers; ++m) {
    // NaN propagates, so a marker missing at either end is missing between.
    out.marker_in_world_m[m] = (1.0 - w) * MarkerAt(s0, m) + w * MarkerAt(s1, m);
  }
  for (int c = 0; c < num_capsules; ++c) {
    const Capsule& a = capsules[static_cast<std::size_t>(s0) * num_capsules + c];
    const Capsule& b = capsules[static_cast<std::size_t>(s1) * num_capsules + c];
    out.capsules[c].a_in_world_m = (1.0 - w) * a.a_in_world_m + w * b.a_in_world_m;
    out.capsules[c].b_in_world_m = (1.0 - w) * a.b_in_world_m + w * b.b_in_world_m;
    out.capsules[c].radius_m = (1.0 - w) * a.radius_m + w * b.radius_m;
  }
}

Status ValidateSceneTrack(const SceneTrack& track) {
  const auto markers = track.marker_names.size();
  if (track.marker_diameter_m.size() != markers) {
    return InvalidArgumentError("scene '" + track.kind + "': " + std::to_string(markers) +
                           " marker names but " +
                           std::to_string(track.marker_diameter_m.size()) + " diameters");
  }
  std::set<std::string> seen;
  for (std::size_t m = 0; m < markers; ++m) {
    const std::string& name = track.marker_names[m];
    if (name.empty()) return InvalidArgumentError("scene '" + track.kind + "': marker " + std::to_string(m) + " has no name");
    if (!seen.insert(name).second) {
      return InvalidArgumentError("scene '" + track.kind + "': marker name '" + name + "' is used twice");
    }
    if (!(track.marker_diameter_m[m] > 0.0) || !std::isfinite(track.marker_diameter_m[m])) {
      return InvalidArgumentError("scene '" + track.kind + "': marker '" + name +
                             "' has a non-positive diameter");
    }
  }
  if (!(track.sample_rate_hz > 0.0) || !std::isfinite(track.sample_rate_hz)) {
    return InvalidArgumentError("scene '" + track.kind + "': sample rate must be positive");
  }
  if (track.num_samples < 1) return InvalidArgumentError("scene '" + track.kind + "' has no samples");
  if (track.num_capsules < 0) return InvalidArgumentError("scene '" + track.kind + "': negative capsule count");
  if (track.marker_in_world_m.size() != static_cast<std::size_t>(track.num_samples) * markers) {
    return InvalidArgumentError("scene '" + track.kind + "': marker positions do not match " +
                           std::to_string(track.num_samples) + " samples x " +
                           std::to_string(markers) + " markers");
  }
  if (track.capsules.size() !=
      static_cast<std::size_t>(track.num_samples) * static_cast<std::size_t>(track.num_capsules)) {
    return InvalidArgumentError("scene '" + track.kind + "': capsules do not match the sample count");
  }
  for (const Capsule& capsule : track.capsules) {
    if (!(capsule.radius_m >= 0.0)) {
      return InvalidArgumentError("scene '" + track.kind + "': a capsule has a negative radius");
    }
  }
  return Status::Ok();
}

}  // namespace mocap::simulators
