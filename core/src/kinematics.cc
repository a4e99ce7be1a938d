#include "mocap/core/kinematics.h"

#include <cmath>
#include <limits>

namespace mocap {

std::vector<std::optional<RigidTransform>> ComputeWorldFromSegment(
    const Motion& motion, FrameIndex frame) {
  const Skeleton& skeleton = motion.skeleton();
  std::vector<std::optional<RigidTransform>> world(skeleton.size());
  for (int s = 0; s < skeleton.size(); ++s) {
    const SegmentIndex index(s);
    if (!motion.present(frame, index)) continue;
    const SegmentIndex parent = skeleton.segment(index).parent;
    const RigidTransform& local = motion.parent_from_segment(frame, index);
    if (!parent.valid()) {
      world[s] = local;
    } else if (world[parent.value()]) {  // parents precede children
      world[s] = *world[parent.value()] * local;
    }
  }
  return world;
}

std::string_view TrajectoryFrameName(TrajectoryFrame frame) {
  switch (frame) {
    case TrajectoryFrame::kWorld: return "world";
    case TrajectoryFrame::kRoot: return "root";
    case TrajectoryFrame::kParent: return "parent";
  }
  return "?";
}

std::optional<TrajectoryFrame> ParseTrajectoryFrame(std::string_view text) {
  for (auto f : {TrajectoryFrame::kWorld, TrajectoryFrame::kRoot,
                 TrajectoryFrame::kParent}) {
    if (TrajectoryFrameName(f) == text) return f;
  }
  return std::nullopt;
}

double HeadingAboutAxisRad(const Eigen::Quaterniond& rotation, Axis up_axis) {
  // Twist of q about unit axis u: the quaternion (w, (v.u) u), normalised.
  const int a = static_cast<int>(up_axis);
  const double w = rotation.w();
  const double v = rotation.vec()[a];
  if (std::abs(w) < 1e-15 && std::abs(v) < 1e-15) return 0.0;  // 180° swing
  return 2.0 * std::atan2(v, w);
}

Result<JointTrajectories> ComputeJointTrajectories(
    const Motion& motion, TrajectoryFrame frame,
    std::optional<SegmentIndex> root) {
  const Skeleton& skeleton = motion.skeleton();
  if (skeleton.size() == 0) return InvalidArgumentError("skeleton has no segments");
  if (!root) root = skeleton.Roots().front();
  if (!root->valid() || root->value() >= skeleton.size() ||
      skeleton.segment(*root).parent.valid()) {
    return InvalidArgumentError("body root must be a root segment");
  }

  JointTrajectories out;
  out.frame = frame;
  out.frame_rate_hz = motion.frame_rate_hz();
  for (const Segment& s : skeleton.segments()) out.joint_names.push_back(s.name);
  out.positions_m.setConstant(motion.num_frames(), 3 * skeleton.size(),
                              std::numeric_limits<double>::quiet_NaN());

  const Eigen::Vector3d up = Eigen::Vector3d::Unit(static_cast<int>(motion.up_axis()));
  for (int f = 0; f < motion.num_frames(); ++f) {
    const auto world = ComputeWorldFromSegment(motion, FrameIndex(f));
    RigidTransform body_from_world;
    if (frame != TrajectoryFrame::kWorld) {
      if (!world[root->value()]) continue;  // no body frame: whole row missing
      const RigidTransform& world_from_root = *world[root->value()];
      const double heading =
          HeadingAboutAxisRad(world_from_root.rotation(), motion.up_axis());
      const RigidTransform world_from_body(
          Eigen::Quaterniond(Eigen::AngleAxisd(heading, up)),
          world_from_root.translation_m());
      body_from_world = world_from_body.Inverse();
    }
    for (int s = 0; s < skeleton.size(); ++s) {
      if (!world[s]) continue;
      Eigen::Vector3d p = body_from_world * world[s]->translation_m();
      if (frame == TrajectoryFrame::kParent) {
        const SegmentIndex parent = skeleton.segments()[s].parent;
        if (parent.valid()) {
          if (!world[parent.value()]) continue;
          p -= body_from_world * world[parent.value()]->translation_m();
        } else {
          p.setZero();  // a root relative to nothing
        }
      }
      out.positions_m.block<1, 3>(f, 3 * s) = p.transpose();
    }
  }
  return out;
}

}  // namespace mocap
