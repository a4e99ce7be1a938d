// A motion: a skeleton plus, per frame and segment, the segment's local
// transform parent_from_segment (for roots: world_from_segment), with missing
// samples marked. The world frame is the lab frame of the source file; its
// gravity (up) axis is recorded.
#pragma once

#include <string>
#include <vector>

#include "mocap/core/ids.h"
#include "mocap/core/rigid_transform.h"
#include "mocap/core/skeleton.h"
#include "mocap/core/time.h"

namespace mocap {

class Motion {
 public:
  Motion() = default;
  // All samples start at the skeleton's base pose and present.
  Motion(Skeleton skeleton, int num_frames, double frame_rate_hz);

  const Skeleton& skeleton() const { return skeleton_; }
  int num_frames() const { return num_frames_; }
  int num_segments() const { return skeleton_.size(); }
  double frame_rate_hz() const { return frame_rate_hz_; }
  Seconds FrameTime(FrameIndex frame) const {
    return SampleTime(frame.value(), frame_rate_hz_);
  }

  const RigidTransform& parent_from_segment(FrameIndex frame,
                                            SegmentIndex segment) const {
    return local_[Offset(frame, segment)];
  }
  void set_parent_from_segment(FrameIndex frame, SegmentIndex segment,
                               const RigidTransform& parent_from_segment) {
    local_[Offset(frame, segment)] = parent_from_segment;
  }
  // False where the source marked the sample missing (HTR 9999999).
  bool present(FrameIndex frame, SegmentIndex segment) const {
    return present_[Offset(frame, segment)] != 0;
  }
  void set_present(FrameIndex frame, SegmentIndex segment, bool present) {
    present_[Offset(frame, segment)] = present ? 1 : 0;
  }

  // World (lab) gravity axis; positive direction is up.
  Axis up_axis() const { return up_axis_; }
  void set_up_axis(Axis axis) { up_axis_ = axis; }

 private:
  std::size_t Offset(FrameIndex frame, SegmentIndex segment) const;

  Skeleton skeleton_;
  int num_frames_ = 0;
  double frame_rate_hz_ = 0.0;
  std::vector<RigidTransform> local_;   // frame-major
  std::vector<unsigned char> present_;  // frame-major
  Axis up_axis_ = Axis::kY;
};

}  // namespace mocap
