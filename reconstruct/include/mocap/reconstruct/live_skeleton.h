// The skeleton of one labelled frame, fast enough for a live view (no
// optimisation): each segment carrying three or more labelled markers is
// fitted rigidly to them from its base pose (Umeyama); a segment with fewer
// follows its parent at its base-pose offset. The offline SolveSkeleton is
// what a take's HTR comes from; this only draws the bones while capturing.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "mocap/core/rigid_transform.h"
#include "mocap/reconstruct/marker_set.h"
#include "mocap/reconstruct/reconstruction.h"

namespace mocap::reconstruct {

class LiveSkeleton {
 public:
  explicit LiveSkeleton(MarkerSet set);

  // Per segment, its origin in the world frame, or nullopt where neither it
  // nor an ancestor carries enough labelled markers. `joints_in_world` is
  // resized to the segment count; its storage is reused.
  void Solve(const LabelledFrame& frame,
             std::vector<std::optional<Eigen::Vector3d>>* joints_in_world);

  // (parent, child) segment pairs: the bones to draw between joints.
  const std::vector<std::pair<int, int>>& bones() const { return bones_; }
  const MarkerSet& marker_set() const { return set_; }

 private:
  MarkerSet set_;
  std::vector<RigidTransform> world_from_segment_base_;
  std::vector<std::vector<int>> markers_by_segment_;
  std::vector<std::pair<int, int>> bones_;
  std::vector<std::optional<RigidTransform>> world_from_segment_;  // scratch
  std::vector<Eigen::Vector3d> model_, seen_;                      // scratch
  std::vector<int> point_of_marker_;                               // scratch
};

}  // namespace mocap::reconstruct
