#include "mocap/reconstruct/live_skeleton.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace mocap::reconstruct {
namespace {

// Hips (root) with 3 markers, Chest (child) with 3, Head (grandchild) with 1.
MarkerSet ThreeSegments() {
  MarkerSet set;
  set.name = "test";
  Segment hips{"Hips", SegmentIndex(), RigidTransform::FromTranslation({0, 0, 1}), 0.3};
  const SegmentIndex h = *set.skeleton.AddSegment(hips);
  const SegmentIndex c =
      *set.skeleton.AddSegment({"Chest", h, RigidTransform::FromTranslation({0, 0, 0.3}), 0.3});
  (void)*set.skeleton.AddSegment({"Head", c, RigidTransform::FromTranslation({0, 0, 0.3}), 0.2});
  set.markers = {{"H1", h, {0.1, 0, 0}, 0.014},
                 {"H2", h, {-0.1, 0, 0}, 0.014},
                 {"H3", h, {0, 0.1, 0}, 0.014},
                 {"C1", c, {0.1, 0, 0.1}, 0.014},
                 {"C2", c, {-0.1, 0, 0.1}, 0.014},
                 {"C3", c, {0, -0.1, 0}, 0.014},
                 {"HEAD", SegmentIndex(2), {0, 0, 0.1}, 0.014}};
  return set;
}

LabelledFrame FrameOf(const MarkerSet& set, const RigidTransform& moved) {
  LabelledFrame frame;
  const auto base = set.BasePositionsM();
  for (int m = 0; m < set.num_markers(); ++m) {
    TrackedPoint point;
    point.position_in_world_m = moved * base[m];
    frame.points.push_back(point);
    frame.labels.push_back(m);
  }
  return frame;
}

TEST(LiveSkeletonTest, FollowsARigidMoveOfTheWholeBody) {
  const MarkerSet set = ThreeSegments();
  LiveSkeleton skeleton(set);
  ASSERT_EQ(skeleton.bones().size(), 2u);
  const RigidTransform moved(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                             Eigen::Vector3d(0.5, -1.0, 0.1));
  std::vector<std::optional<Eigen::Vector3d>> joints;
  skeleton.Solve(FrameOf(set, moved), &joints);
  ASSERT_EQ(joints.size(), 3u);
  const Eigen::Vector3d expected[] = {{0, 0, 1}, {0, 0, 1.3}, {0, 0, 1.6}};
  for (int s = 0; s < 3; ++s) {
    ASSERT_TRUE(joints[s].has_value()) << s;
    // The head has one marker: it follows the chest at its base offset.
    EXPECT_LT((*joints[s] - moved * expected[s]).norm(), 1e-9) << s;
  }
}

TEST(LiveSkeletonTest, UnlabelledOrTooFewMarkersLeaveSegmentsUnsolved) {
  const MarkerSet set = ThreeSegments();
  LiveSkeleton skeleton(set);
  LabelledFrame frame = FrameOf(set, RigidTransform());
  frame.labels[0] = -1;  // hips keep two markers: not enough
  std::vector<std::optional<Eigen::Vector3d>> joints;
  skeleton.Solve(frame, &joints);
  EXPECT_FALSE(joints[0].has_value());
  EXPECT_TRUE(joints[1].has_value());            // the chest has its own three
  EXPECT_TRUE(joints[2].has_value());            // and the head follows it
  frame.labels.assign(frame.labels.size(), 99);  // labels out of range: ignored
  skeleton.Solve(frame, &joints);
  for (const auto& joint : joints) EXPECT_FALSE(joint.has_value());
}

}  // namespace
}  // namespace mocap::reconstruct
