#include "mocap/core/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "mocap/core/motion.h"
#include "mocap/core/skeleton.h"
#include "mocap/testing/matchers.h"
#include "mocap/testing/random_motion.h"

namespace mocap {
namespace {

using mocap::testing::RandomMotion;
using mocap::testing::RandomMotionOptions;
using mocap::testing::RandomRotation;

constexpr double kPi = 3.14159265358979323846;

Segment MakeSegment(std::string name, SegmentIndex parent = SegmentIndex(),
                    const Eigen::Vector3d& offset_m = Eigen::Vector3d::Zero()) {
  Segment s;
  s.name = std::move(name);
  s.parent = parent;
  s.parent_from_segment_base = RigidTransform::FromTranslation(offset_m);
  return s;
}

Eigen::Quaterniond AboutAxis(Axis axis, double angle_rad) {
  return Eigen::Quaterniond(
      Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(static_cast<int>(axis))));
}

// Largest |a - b| over entries; +inf if NaN patterns differ.
double MaxDiffNaNAware(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return std::numeric_limits<double>::infinity();
  }
  double worst = 0.0;
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    for (Eigen::Index c = 0; c < a.cols(); ++c) {
      const bool na = std::isnan(a(r, c));
      const bool nb = std::isnan(b(r, c));
      if (na != nb) return std::numeric_limits<double>::infinity();
      if (!na) worst = std::max(worst, std::abs(a(r, c) - b(r, c)));
    }
  }
  return worst;
}

// --- Skeleton ----------------------------------------------------------------

TEST(SkeletonTest, AddSegmentAssignsConsecutiveIndices) {
  Skeleton skeleton;
  auto root = skeleton.AddSegment(MakeSegment("root"));
  ASSERT_TRUE(root.ok()) << root.status();
  auto child = skeleton.AddSegment(MakeSegment("child", *root));
  ASSERT_TRUE(child.ok()) << child.status();
  EXPECT_EQ(root->value(), 0);
  EXPECT_EQ(child->value(), 1);
  EXPECT_EQ(skeleton.size(), 2);
  EXPECT_EQ(skeleton.segment(*child).name, "child");
  EXPECT_EQ(skeleton.segment(*child).parent, *root);
  EXPECT_EQ(skeleton.segments().size(), 2u);
}

TEST(SkeletonTest, AddSegmentRejectsEmptyName) {
  Skeleton skeleton;
  auto added = skeleton.AddSegment(MakeSegment(""));
  ASSERT_FALSE(added.ok());
  EXPECT_EQ(added.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(skeleton.size(), 0);
}

TEST(SkeletonTest, AddSegmentRejectsDuplicateName) {
  Skeleton skeleton;
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("hips")).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("spine", SegmentIndex(0))).ok());
  auto dup = skeleton.AddSegment(MakeSegment("hips", SegmentIndex(1)));
  ASSERT_FALSE(dup.ok());
  EXPECT_EQ(dup.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(dup.status().message().find("'hips'"), std::string::npos) << dup.status();
  EXPECT_EQ(skeleton.size(), 2);
  // The original keeps its index and parent.
  EXPECT_EQ(skeleton.Find("hips"), SegmentIndex(0));
  EXPECT_FALSE(skeleton.segment(SegmentIndex(0)).parent.valid());
}

TEST(SkeletonTest, AddSegmentRejectsParentNotYetDefined) {
  Skeleton skeleton;
  // The first segment cannot have a parent at all.
  EXPECT_FALSE(skeleton.AddSegment(MakeSegment("a", SegmentIndex(0))).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("a")).ok());
  // Its own index (would be a cycle) and later indices are rejected.
  for (int parent : {1, 2, 100}) {
    auto added = skeleton.AddSegment(MakeSegment("b", SegmentIndex(parent)));
    ASSERT_FALSE(added.ok()) << parent;
    EXPECT_EQ(added.status().code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(added.status().message().find("'b'"), std::string::npos);
  }
  EXPECT_EQ(skeleton.size(), 1);
  EXPECT_EQ(skeleton.Find("b"), std::nullopt);
  // A failed add does not reserve the name.
  EXPECT_TRUE(skeleton.AddSegment(MakeSegment("b", SegmentIndex(0))).ok());
}

TEST(SkeletonTest, FindRootsChildren) {
  // 0 pelvis ─┬─ 1 lfemur ── 3 ltibia
  //           └─ 2 rfemur
  // 4 prop (second root) ── 5 tip
  Skeleton skeleton;
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("pelvis")).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("lfemur", SegmentIndex(0))).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("rfemur", SegmentIndex(0))).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("ltibia", SegmentIndex(1))).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("prop")).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("tip", SegmentIndex(4))).ok());

  EXPECT_EQ(skeleton.Find("pelvis"), SegmentIndex(0));
  EXPECT_EQ(skeleton.Find("ltibia"), SegmentIndex(3));
  EXPECT_EQ(skeleton.Find("tip"), SegmentIndex(5));
  EXPECT_EQ(skeleton.Find("Pelvis"), std::nullopt);  // case matters
  EXPECT_EQ(skeleton.Find(""), std::nullopt);

  EXPECT_EQ(skeleton.Roots(), (std::vector<SegmentIndex>{SegmentIndex(0), SegmentIndex(4)}));
  EXPECT_EQ(skeleton.Children(SegmentIndex(0)),
            (std::vector<SegmentIndex>{SegmentIndex(1), SegmentIndex(2)}));
  EXPECT_EQ(skeleton.Children(SegmentIndex(1)), (std::vector<SegmentIndex>{SegmentIndex(3)}));
  EXPECT_TRUE(skeleton.Children(SegmentIndex(3)).empty());
  EXPECT_EQ(skeleton.Children(SegmentIndex(4)), (std::vector<SegmentIndex>{SegmentIndex(5)}));
}

TEST(SkeletonTest, BoneAxisAndMutableSegment) {
  Skeleton skeleton;
  EXPECT_EQ(skeleton.bone_axis(), Axis::kY);
  skeleton.set_bone_axis(Axis::kZ);
  EXPECT_EQ(skeleton.bone_axis(), Axis::kZ);
  EXPECT_EQ(AxisName(Axis::kX), "X");
  EXPECT_EQ(AxisName(Axis::kZ), "Z");
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("a")).ok());
  skeleton.mutable_segment(SegmentIndex(0)).bone_length_m = 0.25;
  EXPECT_EQ(skeleton.segment(SegmentIndex(0)).bone_length_m, 0.25);
}

TEST(SkeletonDeathTest, SegmentOutOfRangeAborts) {
  Skeleton skeleton;
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("a")).ok());
  EXPECT_DEATH((void)skeleton.segment(SegmentIndex(1)), "out of range");
  EXPECT_DEATH((void)skeleton.segment(SegmentIndex()), "out of range");
}

// --- Motion ------------------------------------------------------------------

TEST(MotionTest, StartsAtBasePoseAndPresent) {
  Skeleton skeleton;
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("a", SegmentIndex(), {1, 2, 3})).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("b", SegmentIndex(0), {0, 0.5, 0})).ok());
  Motion motion(skeleton, 4, 100.0);
  EXPECT_EQ(motion.num_frames(), 4);
  EXPECT_EQ(motion.num_segments(), 2);
  EXPECT_EQ(motion.frame_rate_hz(), 100.0);
  EXPECT_DOUBLE_EQ(motion.FrameTime(FrameIndex(3)).count(), 0.03);
  for (int f = 0; f < 4; ++f) {
    for (int s = 0; s < 2; ++s) {
      EXPECT_TRUE(motion.present(FrameIndex(f), SegmentIndex(s)));
      EXPECT_EQ(motion.parent_from_segment(FrameIndex(f), SegmentIndex(s)).translation_m(),
                skeleton.segments()[s].parent_from_segment_base.translation_m());
    }
  }
  // Samples are independent.
  motion.set_present(FrameIndex(2), SegmentIndex(1), false);
  motion.set_parent_from_segment(FrameIndex(1), SegmentIndex(0),
                                 RigidTransform::FromTranslation({9, 9, 9}));
  EXPECT_FALSE(motion.present(FrameIndex(2), SegmentIndex(1)));
  EXPECT_TRUE(motion.present(FrameIndex(1), SegmentIndex(1)));
  EXPECT_TRUE(motion.present(FrameIndex(2), SegmentIndex(0)));
  EXPECT_EQ(motion.parent_from_segment(FrameIndex(1), SegmentIndex(0)).translation_m(),
            Eigen::Vector3d(9, 9, 9));
  EXPECT_EQ(motion.parent_from_segment(FrameIndex(0), SegmentIndex(0)).translation_m(),
            Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(motion.up_axis(), Axis::kY);
}

TEST(MotionDeathTest, OutOfRangeSampleAborts) {
  Skeleton skeleton;
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("a")).ok());
  const Motion motion(skeleton, 2, 30.0);
  EXPECT_DEATH((void)motion.present(FrameIndex(2), SegmentIndex(0)), "out of range");
  EXPECT_DEATH((void)motion.present(FrameIndex(0), SegmentIndex(1)), "out of range");
}

// --- Forward kinematics ------------------------------------------------------

// Slow, obvious forward kinematics: walk up the parents recursively.
std::optional<RigidTransform> SlowWorldFromSegment(const Motion& motion, FrameIndex frame, int s) {
  if (!motion.present(frame, SegmentIndex(s))) return std::nullopt;
  const RigidTransform& local = motion.parent_from_segment(frame, SegmentIndex(s));
  const SegmentIndex parent = motion.skeleton().segments()[s].parent;
  if (!parent.valid()) return local;
  const auto world_from_parent = SlowWorldFromSegment(motion, frame, parent.value());
  if (!world_from_parent) return std::nullopt;
  return *world_from_parent * local;
}

bool AncestorMissing(const Motion& motion, FrameIndex frame, int s) {
  for (SegmentIndex p = motion.skeleton().segments()[s].parent; p.valid();
       p = motion.skeleton().segment(p).parent) {
    if (!motion.present(frame, p)) return true;
  }
  return false;
}

struct MotionCase {
  std::uint32_t seed;
  int num_roots;
  bool translating_children;
};
const std::vector<MotionCase> kCases = {{1, 1, false}, {2, 1, true}, {3, 2, false}, {4, 3, true},
                                        {5, 1, false}, {6, 2, true}, {7, 4, false}, {8, 1, true}};

Motion CaseMotion(const MotionCase& c, bool with_missing) {
  RandomMotionOptions options;
  options.num_segments = 15;
  options.num_frames = 25;
  options.num_roots = c.num_roots;
  options.translating_children = c.translating_children;
  options.with_missing = with_missing;
  return RandomMotion(c.seed, options);
}

TEST(ComputeWorldFromSegmentTest, AgreesWithRecursiveProductOfLocals) {
  int missing_by_ancestor = 0;
  int missing_self = 0;
  int present = 0;
  for (const MotionCase& c : kCases) {
    const Motion motion = CaseMotion(c, /*with_missing=*/true);
    for (int f = 0; f < motion.num_frames(); ++f) {
      const auto world = ComputeWorldFromSegment(motion, FrameIndex(f));
      ASSERT_EQ(static_cast<int>(world.size()), motion.num_segments());
      for (int s = 0; s < motion.num_segments(); ++s) {
        const auto expected = SlowWorldFromSegment(motion, FrameIndex(f), s);
        ASSERT_EQ(world[s].has_value(), expected.has_value())
            << "seed " << c.seed << " frame " << f << " segment " << s;
        const bool self = motion.present(FrameIndex(f), SegmentIndex(s));
        const bool ancestor = AncestorMissing(motion, FrameIndex(f), s);
        // Missing propagates to descendants, and only to them.
        EXPECT_EQ(world[s].has_value(), self && !ancestor);
        if (!self) ++missing_self;
        if (self && ancestor) ++missing_by_ancestor;
        if (expected) {
          ++present;
          EXPECT_THAT(*world[s], testing::RigidTransformNear(*expected, 1e-12, 1e-12));
        }
      }
    }
  }
  // The cases really exercise missing samples and their propagation.
  EXPECT_GT(missing_self, 20);
  EXPECT_GT(missing_by_ancestor, 5);
  EXPECT_GT(present, 1000);
}

TEST(ComputeWorldFromSegmentTest, HandBuiltChain) {
  // root at (1, 0, 0) rotated 90 degrees about z; child 1 m along the
  // root's x; grandchild 1 m along the child's x.
  Skeleton skeleton;
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("root")).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("child", SegmentIndex(0), {1, 0, 0})).ok());
  ASSERT_TRUE(skeleton.AddSegment(MakeSegment("tip", SegmentIndex(1), {1, 0, 0})).ok());
  Motion motion(skeleton, 1, 30.0);
  motion.set_parent_from_segment(FrameIndex(0), SegmentIndex(0),
                                 RigidTransform(AboutAxis(Axis::kZ, kPi / 2), {1, 0, 0}));
  const auto world = ComputeWorldFromSegment(motion, FrameIndex(0));
  ASSERT_TRUE(world[2].has_value());
  EXPECT_LT((world[1]->translation_m() - Eigen::Vector3d(1, 1, 0)).norm(), 1e-12);
  EXPECT_LT((world[2]->translation_m() - Eigen::Vector3d(1, 2, 0)).norm(), 1e-12);
}

// --- Joint trajectories --------------------------------------------------------

TEST(TrajectoryFrameTest, NamesRoundTrip) {
  for (auto f : {TrajectoryFrame::kWorld, TrajectoryFrame::kRoot, TrajectoryFrame::kParent}) {
    EXPECT_EQ(ParseTrajectoryFrame(TrajectoryFrameName(f)), f);
  }
  EXPECT_EQ(TrajectoryFrameName(TrajectoryFrame::kRoot), "root");
  EXPECT_EQ(ParseTrajectoryFrame("body"), std::nullopt);
  EXPECT_EQ(ParseTrajectoryFrame(""), std::nullopt);
}

TEST(JointTrajectoriesTest, WorldEqualsWorldTranslations) {
  for (const MotionCase& c : kCases) {
    const Motion motion = CaseMotion(c, /*with_missing=*/true);
    auto traj = ComputeJointTrajectories(motion, TrajectoryFrame::kWorld);
    ASSERT_TRUE(traj.ok()) << traj.status();
    EXPECT_EQ(traj->frame, TrajectoryFrame::kWorld);
    EXPECT_EQ(traj->frame_rate_hz, motion.frame_rate_hz());
    ASSERT_EQ(traj->num_frames(), motion.num_frames());
    ASSERT_EQ(traj->num_joints(), motion.num_segments());
    ASSERT_EQ(traj->positions_m.cols(), 3 * motion.num_segments());
    for (int s = 0; s < motion.num_segments(); ++s) {
      EXPECT_EQ(traj->joint_names[s], motion.skeleton().segments()[s].name);
    }
    for (int f = 0; f < motion.num_frames(); ++f) {
      for (int s = 0; s < motion.num_segments(); ++s) {
        const auto expected = SlowWorldFromSegment(motion, FrameIndex(f), s);
        const Eigen::Vector3d p = traj->Position(f, s);
        if (!expected) {
          EXPECT_TRUE(p.array().isNaN().all()) << "frame " << f << " joint " << s;
        } else {
          EXPECT_LT((p - expected->translation_m()).norm(), 1e-12);
        }
      }
    }
  }
}

// Applies world_motion to every root: world'_from_root = world_motion * world_from_root.
Motion MoveWorld(const Motion& motion, const RigidTransform& world_motion) {
  Motion moved = motion;
  for (int f = 0; f < motion.num_frames(); ++f) {
    for (SegmentIndex root : motion.skeleton().Roots()) {
      moved.set_parent_from_segment(FrameIndex(f), root,
                                    world_motion * motion.parent_from_segment(FrameIndex(f), root));
    }
  }
  return moved;
}

JointTrajectories MustCompute(const Motion& motion, TrajectoryFrame frame,
                              std::optional<SegmentIndex> root = std::nullopt) {
  auto traj = ComputeJointTrajectories(motion, frame, root);
  if (!traj.ok()) {
    ADD_FAILURE() << traj.status();
    return {};
  }
  return std::move(traj).value();
}

TEST(JointTrajectoriesTest, BodyFramesInvariantToHeadingAndTranslation) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  std::uniform_real_distribution<double> shift(-5.0, 5.0);
  for (Axis up : {Axis::kY, Axis::kZ, Axis::kX}) {
    for (const MotionCase& c : kCases) {
      Motion motion = CaseMotion(c, /*with_missing=*/true);
      motion.set_up_axis(up);
      const RigidTransform world_motion(AboutAxis(up, yaw(rng)),
                                        {shift(rng), shift(rng), shift(rng)});
      const Motion moved = MoveWorld(motion, world_motion);
      for (auto frame : {TrajectoryFrame::kRoot, TrajectoryFrame::kParent}) {
        const JointTrajectories a = MustCompute(motion, frame);
        const JointTrajectories b = MustCompute(moved, frame);
        EXPECT_LT(MaxDiffNaNAware(a.positions_m, b.positions_m), 1e-9)
            << "up " << AxisName(up) << " seed " << c.seed << " " << TrajectoryFrameName(frame);
      }
      // The world trajectories do change.
      const JointTrajectories wa = MustCompute(motion, TrajectoryFrame::kWorld);
      const JointTrajectories wb = MustCompute(moved, TrajectoryFrame::kWorld);
      EXPECT_GT(MaxDiffNaNAware(wa.positions_m, wb.positions_m), 1e-3);
    }
  }
}

TEST(JointTrajectoriesTest, BodyFrameDependsOnWhichAxisIsUp) {
  // A rotation about a horizontal axis is not removed: kRoot must change.
  // (Guards against an implementation that ignores up_axis.)
  for (const MotionCase& c : kCases) {
    for (Axis up : {Axis::kY, Axis::kZ}) {
      Motion motion = CaseMotion(c, /*with_missing=*/false);
      motion.set_up_axis(up);
      const Axis other = up == Axis::kY ? Axis::kZ : Axis::kY;
      const Motion tilted = MoveWorld(motion, RigidTransform::FromRotation(AboutAxis(other, 0.7)));
      const JointTrajectories a = MustCompute(motion, TrajectoryFrame::kRoot);
      const JointTrajectories b = MustCompute(tilted, TrajectoryFrame::kRoot);
      EXPECT_GT(MaxDiffNaNAware(a.positions_m, b.positions_m), 1e-3)
          << "up " << AxisName(up) << " seed " << c.seed;
    }
  }
}

TEST(JointTrajectoriesTest, RootFrameIsWorldMinusRootRotatedAboutUp) {
  for (Axis up : {Axis::kY, Axis::kZ}) {
    for (const MotionCase& c : kCases) {
      Motion motion = CaseMotion(c, /*with_missing=*/true);
      motion.set_up_axis(up);
      const int u = static_cast<int>(up);
      const JointTrajectories world = MustCompute(motion, TrajectoryFrame::kWorld);
      const JointTrajectories body = MustCompute(motion, TrajectoryFrame::kRoot);
      EXPECT_EQ(body.frame, TrajectoryFrame::kRoot);
      int checked = 0;
      for (int f = 0; f < motion.num_frames(); ++f) {
        const bool root_present = motion.present(FrameIndex(f), SegmentIndex(0));
        if (!root_present) {
          EXPECT_TRUE(body.positions_m.row(f).array().isNaN().all()) << "frame " << f;
          continue;
        }
        // The body root sits at the origin.
        EXPECT_LT(body.Position(f, 0).norm(), 1e-12);
        const Eigen::Vector3d root_in_world = world.Position(f, 0);
        for (int s = 0; s < motion.num_segments(); ++s) {
          const Eigen::Vector3d p_world = world.Position(f, s);
          const Eigen::Vector3d p_body = body.Position(f, s);
          if (std::isnan(p_world[0])) {
            EXPECT_TRUE(p_body.array().isNaN().all());
            continue;
          }
          // A rotation about up plus a translation to the root: the height
          // above the root and the horizontal distance are kept.
          const Eigen::Vector3d rel = p_world - root_in_world;
          EXPECT_NEAR(p_body[u], rel[u], 1e-12);
          Eigen::Vector3d rel_h = rel;
          Eigen::Vector3d body_h = p_body;
          rel_h[u] = 0.0;
          body_h[u] = 0.0;
          EXPECT_NEAR(body_h.norm(), rel_h.norm(), 1e-12);
          ++checked;
        }
      }
      EXPECT_GT(checked, 100);
    }
  }
}

TEST(JointTrajectoriesTest, RootFrameForPureHeadingRootIsRootLocal) {
  // If the root only turns about up, removing the heading removes its whole
  // rotation: kRoot positions are root-local coordinates.
  std::mt19937 rng(88);
  std::uniform_real_distribution<double> yaw(-3.0, 3.0);
  for (Axis up : {Axis::kY, Axis::kZ}) {
    for (const MotionCase& c : kCases) {
      Motion motion = CaseMotion(c, /*with_missing=*/false);
      motion.set_up_axis(up);
      for (int f = 0; f < motion.num_frames(); ++f) {
        const RigidTransform& old = motion.parent_from_segment(FrameIndex(f), SegmentIndex(0));
        motion.set_parent_from_segment(
            FrameIndex(f), SegmentIndex(0),
            RigidTransform(AboutAxis(up, yaw(rng)), old.translation_m()));
      }
      const JointTrajectories body = MustCompute(motion, TrajectoryFrame::kRoot);
      for (int f = 0; f < motion.num_frames(); ++f) {
        const auto world = ComputeWorldFromSegment(motion, FrameIndex(f));
        const RigidTransform root_from_world = world[0]->Inverse();
        for (int s = 0; s < motion.num_segments(); ++s) {
          const Eigen::Vector3d expected = root_from_world * world[s]->translation_m();
          EXPECT_LT((body.Position(f, s) - expected).norm(), 1e-12)
              << "up " << AxisName(up) << " seed " << c.seed << " joint " << s;
        }
      }
    }
  }
}

TEST(JointTrajectoriesTest, ParentIsJointMinusParentJointInBodyFrame) {
  for (Axis up : {Axis::kY, Axis::kZ}) {
    for (const MotionCase& c : kCases) {
      Motion motion = CaseMotion(c, /*with_missing=*/true);
      motion.set_up_axis(up);
      const JointTrajectories world = MustCompute(motion, TrajectoryFrame::kWorld);
      const JointTrajectories body = MustCompute(motion, TrajectoryFrame::kRoot);
      const JointTrajectories rel = MustCompute(motion, TrajectoryFrame::kParent);
      EXPECT_EQ(rel.frame, TrajectoryFrame::kParent);
      for (int f = 0; f < motion.num_frames(); ++f) {
        if (!motion.present(FrameIndex(f), SegmentIndex(0))) {
          EXPECT_TRUE(rel.positions_m.row(f).array().isNaN().all());
          continue;
        }
        for (int s = 0; s < motion.num_segments(); ++s) {
          const SegmentIndex parent = motion.skeleton().segments()[s].parent;
          const Eigen::Vector3d p = rel.Position(f, s);
          if (!parent.valid()) {
            if (!std::isnan(world.Position(f, s)[0])) {
              EXPECT_EQ(p, Eigen::Vector3d::Zero()) << "root " << s;
            }
            continue;
          }
          const Eigen::Vector3d joint_w = world.Position(f, s);
          const Eigen::Vector3d parent_w = world.Position(f, parent.value());
          if (std::isnan(joint_w[0]) || std::isnan(parent_w[0])) {
            EXPECT_TRUE(p.array().isNaN().all()) << "frame " << f << " joint " << s;
            continue;
          }
          EXPECT_NEAR(p.norm(), (joint_w - parent_w).norm(), 1e-12);
          EXPECT_LT((p - (body.Position(f, s) - body.Position(f, parent.value()))).norm(), 1e-12);
        }
      }
    }
  }
}

TEST(JointTrajectoriesTest, ExplicitBodyRoot) {
  const Motion motion = CaseMotion({11, 3, false}, /*with_missing=*/false);
  const std::vector<SegmentIndex> roots = motion.skeleton().Roots();
  ASSERT_EQ(roots.size(), 3u);
  for (SegmentIndex root : roots) {
    const JointTrajectories body = MustCompute(motion, TrajectoryFrame::kRoot, root);
    for (int f = 0; f < motion.num_frames(); ++f) {
      EXPECT_LT(body.Position(f, root.value()).norm(), 1e-12);
    }
  }
  // The default is the first root.
  const JointTrajectories def = MustCompute(motion, TrajectoryFrame::kRoot);
  const JointTrajectories first = MustCompute(motion, TrajectoryFrame::kRoot, roots[0]);
  EXPECT_EQ(MaxDiffNaNAware(def.positions_m, first.positions_m), 0.0);
  const JointTrajectories second = MustCompute(motion, TrajectoryFrame::kRoot, roots[1]);
  EXPECT_GT(MaxDiffNaNAware(def.positions_m, second.positions_m), 1e-3);
}

TEST(JointTrajectoriesTest, Errors) {
  const Motion empty(Skeleton(), 3, 30.0);
  for (auto frame : {TrajectoryFrame::kWorld, TrajectoryFrame::kRoot, TrajectoryFrame::kParent}) {
    auto traj = ComputeJointTrajectories(empty, frame);
    ASSERT_FALSE(traj.ok());
    EXPECT_EQ(traj.status().code(), ErrorCode::kInvalidArgument);
  }

  const Motion motion = CaseMotion({12, 1, false}, /*with_missing=*/false);
  const SegmentIndex child(motion.num_segments() - 1);
  ASSERT_TRUE(motion.skeleton().segment(child).parent.valid());
  for (SegmentIndex bad :
       {child, SegmentIndex(motion.num_segments()), SegmentIndex(-1), SegmentIndex(1000)}) {
    auto traj = ComputeJointTrajectories(motion, TrajectoryFrame::kRoot, bad);
    ASSERT_FALSE(traj.ok()) << bad;
    EXPECT_EQ(traj.status().code(), ErrorCode::kInvalidArgument);
  }
  EXPECT_TRUE(ComputeJointTrajectories(motion, TrajectoryFrame::kRoot, SegmentIndex(0)).ok());
}

TEST(JointTrajectoriesTest, ZeroFrames) {
  const Motion motion(CaseMotion({13, 1, false}, false).skeleton(), 0, 60.0);
  const JointTrajectories traj = MustCompute(motion, TrajectoryFrame::kRoot);
  EXPECT_EQ(traj.num_frames(), 0);
  EXPECT_EQ(traj.num_joints(), motion.num_segments());
}

// --- Heading -----------------------------------------------------------------

double WrapToPi(double angle) { return std::remainder(angle, 2.0 * kPi); }

TEST(HeadingTest, PureRotationAboutUpGivesItsAngle) {
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> yaw(-3.0 * kPi, 3.0 * kPi);
  for (Axis up : {Axis::kX, Axis::kY, Axis::kZ}) {
    for (int i = 0; i < 500; ++i) {
      const double angle = yaw(rng);
      const Eigen::Quaterniond q = AboutAxis(up, angle);
      EXPECT_NEAR(WrapToPi(HeadingAboutAxisRad(q, up) - angle), 0.0, 1e-12);
      // -q is the same rotation.
      const Eigen::Quaterniond neg(-q.coeffs());
      EXPECT_NEAR(WrapToPi(HeadingAboutAxisRad(neg, up) - angle), 0.0, 1e-12);
    }
    EXPECT_EQ(HeadingAboutAxisRad(Eigen::Quaterniond::Identity(), up), 0.0);
  }
}

TEST(HeadingTest, TiltAboutHorizontalAxisDoesNotChangeHeading) {
  std::mt19937 rng(100);
  std::uniform_real_distribution<double> angle(-kPi + 0.01, kPi - 0.01);
  for (Axis up : {Axis::kY, Axis::kZ}) {
    const Eigen::Vector3d u = Eigen::Vector3d::Unit(static_cast<int>(up));
    for (int i = 0; i < 500; ++i) {
      // A random horizontal axis.
      Eigen::Vector3d h = RandomRotation(rng) * Eigen::Vector3d::UnitX();
      h -= h.dot(u) * u;
      h.normalize();
      const double yaw = angle(rng);
      const Eigen::Quaterniond tilt(Eigen::AngleAxisd(angle(rng), h));
      const Eigen::Quaterniond turn = AboutAxis(up, yaw);
      EXPECT_NEAR(WrapToPi(HeadingAboutAxisRad(turn * tilt, up) - yaw), 0.0, 1e-12);
      EXPECT_NEAR(WrapToPi(HeadingAboutAxisRad(tilt * turn, up) - yaw), 0.0, 1e-12);
      // Tilt alone has no heading.
      EXPECT_NEAR(WrapToPi(HeadingAboutAxisRad(tilt, up)), 0.0, 1e-12);
    }
  }
}

TEST(HeadingTest, TurningTheWorldAddsToHeading) {
  std::mt19937 rng(101);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  for (Axis up : {Axis::kX, Axis::kY, Axis::kZ}) {
    for (int i = 0; i < 500; ++i) {
      const Eigen::Quaterniond q = RandomRotation(rng);
      const double yaw = angle(rng);
      const double before = HeadingAboutAxisRad(q, up);
      const double after = HeadingAboutAxisRad(AboutAxis(up, yaw) * q, up);
      EXPECT_NEAR(WrapToPi(after - before - yaw), 0.0, 1e-9);
      // Removing the heading leaves a rotation with zero heading.
      const Eigen::Quaterniond rest = AboutAxis(up, -before) * q;
      EXPECT_NEAR(WrapToPi(HeadingAboutAxisRad(rest, up)), 0.0, 1e-9);
    }
  }
}

}  // namespace
}  // namespace mocap
