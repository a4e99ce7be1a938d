// Random skeletons and motions for property tests (fixed seeds).
#pragma once

#include <cstdint>
#include <random>

#include "mocap/core/motion.h"

namespace mocap::testing {

struct RandomMotionOptions {
  int num_segments = 12;
  int num_frames = 20;
  int num_roots = 1;
  double frame_rate_hz = 120.0;
  double max_offset_m = 0.5;
  // Segments (besides roots) whose translation changes every frame, as BVH
  // six-channel joints do.
  bool translating_children = false;
  bool with_missing = false;  // mark a few samples missing
};

Motion RandomMotion(std::uint32_t seed, const RandomMotionOptions& options = {});
Eigen::Quaterniond RandomRotation(std::mt19937& rng);

// Largest distance (m) between corresponding world joint positions of two
// motions with the same segment names; +inf if their shapes or missing
// samples differ.
double MaxWorldJointDistanceM(const Motion& a, const Motion& b);

}  // namespace mocap::testing
