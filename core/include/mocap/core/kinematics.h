// Forward kinematics and the analysis core's input signals.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "mocap/core/motion.h"
#include "mocap/core/status.h"

namespace mocap {

// world_from_segment for every segment at one frame; nullopt where the
// segment or one of its ancestors is missing.
std::vector<std::optional<RigidTransform>> ComputeWorldFromSegment(const Motion& motion,
                                                                   FrameIndex frame);

// In which frame joint positions are expressed (analysis-core.md "Input").
enum class TrajectoryFrame {
  kWorld,   // lab frame of the source
  kRoot,    // body frame: root at the origin, root heading (rotation about
            // the world up axis) removed; the paper's default reading (a)
  kParent,  // joint minus its parent joint, in the body frame; reading (b)
};
std::string_view TrajectoryFrameName(TrajectoryFrame frame);
std::optional<TrajectoryFrame> ParseTrajectoryFrame(std::string_view text);

// Joint (segment origin) positions over time, metres.
struct JointTrajectories {
  TrajectoryFrame frame = TrajectoryFrame::kWorld;
  double frame_rate_hz = 0.0;
  std::vector<std::string> joint_names;  // one per segment, skeleton order
  // Row = frame; columns 3j..3j+2 = x, y, z of joint j. NaN where missing.
  Eigen::MatrixXd positions_m;

  int num_frames() const { return static_cast<int>(positions_m.rows()); }
  int num_joints() const { return static_cast<int>(joint_names.size()); }
  Eigen::Vector3d Position(int row, int joint) const {  // row: the frame
    return positions_m.block<1, 3>(row, 3 * joint).transpose();
  }
};

// `root` picks the body root for kRoot/kParent (default: the first root).
// Fails when the skeleton is empty or `root` is not a root segment.
Result<JointTrajectories> ComputeJointTrajectories(const Motion& motion, TrajectoryFrame frame,
                                                   std::optional<SegmentIndex> root = std::nullopt);

// Rotation about `up_axis` contained in `rotation` (swing-twist split), as
// the heading the body frame removes. Radians.
double HeadingAboutAxisRad(const Eigen::Quaterniond& rotation, Axis up_axis);

}  // namespace mocap
