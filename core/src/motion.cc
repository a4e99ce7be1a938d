#include "mocap/core/motion.h"

#include <cstdlib>
#include <iostream>

namespace mocap {

Motion::Motion(Skeleton skeleton, int num_frames, double frame_rate_hz)
    : skeleton_(std::move(skeleton)), num_frames_(num_frames), frame_rate_hz_(frame_rate_hz) {
  MOCAP_CHECK(num_frames >= 0, "Motion: negative frame count");
  const std::size_t n = static_cast<std::size_t>(num_frames) * skeleton_.size();
  local_.resize(n);
  present_.assign(n, 1);
  for (int f = 0; f < num_frames; ++f) {
    for (int s = 0; s < skeleton_.size(); ++s) {
      local_[static_cast<std::size_t>(f) * skeleton_.size() + s] =
          skeleton_.segments()[s].parent_from_segment_base;
    }
  }
}

std::size_t Motion::Offset(FrameIndex frame, SegmentIndex segment) const {
  MOCAP_CHECK(frame.value() >= 0 && frame.value() < num_frames_ && segment.value() >= 0 &&
                  segment.value() < skeleton_.size(),
              "Motion: sample (frame " + std::to_string(frame.value()) + ", segment " +
                  std::to_string(segment.value()) + ") out of range");
  return static_cast<std::size_t>(frame.value()) * skeleton_.size() + segment.value();
}

}  // namespace mocap
