#include "mocap/testing/random_motion.h"

#include <cmath>
#include <limits>

#include "mocap/core/kinematics.h"

namespace mocap::testing {

Eigen::Quaterniond RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}

Motion RandomMotion(std::uint32_t seed, const RandomMotionOptions& options) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> offset(-options.max_offset_m,
                                                options.max_offset_m);
  auto random_vector = [&] {
    return Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
  };
  Skeleton skeleton;
  for (int i = 0; i < options.num_segments; ++i) {
    Segment s;
    s.name = "seg" + std::to_string(i);
    if (i >= options.num_roots) {
      std::uniform_int_distribution<int> parent(0, i - 1);
      s.parent = SegmentIndex(parent(rng));
    }
    s.parent_from_segment_base = RigidTransform(RandomRotation(rng), random_vector());
    s.bone_length_m = offset(rng);
    auto added = skeleton.AddSegment(s);
    if (!added.ok()) std::abort();
  }
  Motion motion(skeleton, options.num_frames, options.frame_rate_hz);
  std::bernoulli_distribution missing(0.05);
  for (int f = 0; f < options.num_frames; ++f) {
    for (int s = 0; s < options.num_segments; ++s) {
      const Segment& seg = skeleton.segments()[s];
      Eigen::Vector3d t = seg.parent_from_segment_base.translation_m();
      if (!seg.parent.valid() || options.translating_children) t = random_vector();
      motion.set_parent_from_segment(FrameIndex(f), SegmentIndex(s),
                                     RigidTransform(RandomRotation(rng), t));
      if (options.with_missing && missing(rng)) {
        motion.set_present(FrameIndex(f), SegmentIndex(s), false);
      }
    }
  }
  return motion;
}

double MaxWorldJointDistanceM(const Motion& a, const Motion& b) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (a.num_frames() != b.num_frames() || a.num_segments() != b.num_segments()) {
    return kInf;
  }
  double worst = 0.0;
  for (int f = 0; f < a.num_frames(); ++f) {
    const auto wa = ComputeWorldFromSegment(a, FrameIndex(f));
    const auto wb = ComputeWorldFromSegment(b, FrameIndex(f));
    for (int s = 0; s < a.num_segments(); ++s) {
      const auto sb = b.skeleton().Find(a.skeleton().segments()[s].name);
      if (!sb) return kInf;
      const auto& pa = wa[s];
      const auto& pb = wb[sb->value()];
      if (pa.has_value() != pb.has_value()) return kInf;
      if (pa) worst = std::max(worst, (pa->translation_m() - pb->translation_m()).norm());
    }
  }
  return worst;
}

}  // namespace mocap::testing
