// What the virtual cameras film: markers (spheres) and the body parts that
// can hide them (capsules), sampled over time in the world (lab) frame. Wand,
// L-frame and performer scenes all become a SceneTrack; the renderer and the
// take writer only see this.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mocap/core/status.h"

namespace mocap::simulators {

// A segment of the body approximated as a capsule (all points within
// radius_m of the segment a..b), world frame, metres. Occludes markers.
struct Capsule {
  Eigen::Vector3d a_in_world_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_in_world_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

// The scene at one instant.
struct SceneSnapshot {
  // One per marker, in SceneTrack::marker_names order. NaN where the marker
  // does not exist at this instant (the source motion had no data).
  std::vector<Eigen::Vector3d> marker_in_world_m;
  std::vector<Capsule> capsules;
};

// A scene sampled at a fixed rate; positions between samples are linear
// interpolations (samples are dense enough, >= the camera rate, that this is
// well below the blur of a marker image).
struct SceneTrack {
  std::string kind;                       // "wand", "lframe", "performer"
  std::vector<std::string> marker_names;  // unique
  std::vector<double> marker_diameter_m;  // one per marker
  double sample_rate_hz = 0.0;
  int num_samples = 0;
  int num_capsules = 0;  // the same number at every sample
  // Sample-major: marker_in_world_m[s * num_markers() + m]; NaN if absent.
  std::vector<Eigen::Vector3d> marker_in_world_m;
  // Sample-major: capsules[s * num_capsules + c].
  std::vector<Capsule> capsules;

  int num_markers() const { return static_cast<int>(marker_names.size()); }
  double duration_s() const {
    return num_samples > 1 ? (num_samples - 1) / sample_rate_hz : 0.0;
  }
  const Eigen::Vector3d& MarkerAt(int sample, int marker) const {
    return marker_in_world_m[static_cast<std::size_t>(sample) * marker_names.size() + marker];
  }
  // The scene at `time_s` (clamped to [0, duration_s()]). Reuses `out`'s
  // storage, so calling it per frame does not allocate after the first call.
  void SnapshotAt(double time_s, SceneSnapshot& out) const;
};

// Checks sizes agree, names are unique and non-empty, diameters positive,
// the rate positive and capsule radii non-negative.
Status ValidateSceneTrack(const SceneTrack& track);

}  // namespace mocap::simulators
