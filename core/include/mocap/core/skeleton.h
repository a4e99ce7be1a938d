// A skeleton: named segments in a parent hierarchy with a base pose. Each
// segment has its own frame; its origin is the joint centre at the proximal
// end. Segments are stored parents-first, so one forward pass is enough for
// forward kinematics.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "mocap/core/ids.h"
#include "mocap/core/rigid_transform.h"
#include "mocap/core/status.h"

namespace mocap {

enum class Axis { kX = 0, kY = 1, kZ = 2 };
std::string_view AxisName(Axis axis);  // "X", "Y", "Z"

struct Segment {
  std::string name;
  SegmentIndex parent;  // invalid for a root (HTR parent GLOBAL)
  // Base (reference) pose of this segment relative to its parent; for a root,
  // relative to the world (lab) frame. Metres.
  RigidTransform parent_from_segment_base;
  // Signed bone length along the skeleton's bone axis, metres (HTR
  // BoneLength; informational, not used by forward kinematics).
  double bone_length_m = 0.0;
  // True for a point that carries no motion of its own (BVH "End Site", the
  // tip of a leaf ASF bone); it moves rigidly with its parent.
  bool end_site = false;
};

class Skeleton {
 public:
  // Appends a segment. Fails if the name is empty or taken, or the parent is
  // not an existing segment (parents must be added before children).
  Result<SegmentIndex> AddSegment(Segment segment);

  int size() const { return static_cast<int>(segments_.size()); }
  const Segment& segment(SegmentIndex index) const;
  Segment& mutable_segment(SegmentIndex index);
  const std::vector<Segment>& segments() const { return segments_; }
  std::optional<SegmentIndex> Find(std::string_view name) const;
  std::vector<SegmentIndex> Roots() const;
  std::vector<SegmentIndex> Children(SegmentIndex index) const;

  // The local axis bones lie along (HTR BoneLengthAxis).
  Axis bone_axis() const { return bone_axis_; }
  void set_bone_axis(Axis axis) { bone_axis_ = axis; }

 private:
  std::vector<Segment> segments_;
  std::unordered_map<std::string, int> index_by_name_;
  Axis bone_axis_ = Axis::kY;
};

}  // namespace mocap
