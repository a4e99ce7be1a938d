// Rigid bodies: a named cluster of markers fixed to one object (a drone, a
// headset, a tool), tracked in 6 DoF. The definition is the markers'
// positions in the body's own frame, kept in a rigidbodies.yaml file; it is
// made from a static capture of the object (DefineRigidBody), or written by
// hand.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::reconstruct {

struct RigidBodyDefinition {
  std::string name;  // unique in its set; letters, digits, '_', '-', '.'
  std::vector<Eigen::Vector3d> markers_in_body_m;  // 3 to 32 markers
};

struct RigidBodySet {
  std::vector<RigidBodyDefinition> bodies;
  int Find(std::string_view name) const;  // index, or -1
};

// Names unique and well formed, 3 to 32 markers per body, markers at least
// 5 mm apart (closer ones merge into one blob), finite coordinates.
Status ValidateRigidBodies(const RigidBodySet& set);

// rigidbodies.yaml:
//   rigid_bodies:
//     - name: drone1
//       markers_mm: [[0.0, 0.0, 0.0], [120.0, 0.0, 10.0], ...]
// Errors name the file and line.
Result<RigidBodySet> ParseRigidBodies(std::string_view text, std::string_view file_name);
Result<RigidBodySet> ReadRigidBodies(const std::filesystem::path& path);
std::string FormatRigidBodies(const RigidBodySet& set);
// Written to a temporary file and renamed: an existing file is never left
// half written.
Status WriteRigidBodies(const std::filesystem::path& path, const RigidBodySet& set);

// A body from its markers as seen now (world frame, e.g. averaged over a
// static capture): the body frame's origin is their centroid and its axes
// are the world's, so the pose reads as "where it was defined".
Result<RigidBodyDefinition> DefineRigidBody(std::string name,
                                            std::span<const Eigen::Vector3d> markers_in_world_m);

// Bodies the tracker could confuse: two bodies, or a body and its own
// mirror image, or a body and itself under another marker order (a
// symmetric layout: its orientation is ambiguous), whose shapes match to
// within `min_separation_m` RMS after the best alignment. One message per
// problem, naming the bodies and the separation in mm.
struct GeometryProblem {
  std::string message;
  double separation_m = 0.0;  // RMS marker distance after the best alignment
};
std::vector<GeometryProblem> CheckRigidBodyGeometry(const RigidBodySet& set,
                                                    double min_separation_m = 0.004);

}  // namespace mocap::reconstruct
