// The shared test support checks itself: matchers that can fail and say why,
// an allocation counter that counts.
#include "mocap/testing/matchers.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <string>

#include "mocap/testing/allocation_counter.h"

namespace mocap::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

Eigen::Quaterniond AboutZ(double angle_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()));
}

TEST(RotationNear, AcceptsWithinTheAngleAndBothSignsOfTheQuaternion) {
  const Eigen::Quaterniond q = AboutZ(0.3);
  EXPECT_THAT(AboutZ(0.3 + 1e-7), RotationNear(q, 1e-6));
  EXPECT_THAT(Eigen::Quaterniond(-q.coeffs()), RotationNear(q, 1e-12));
  EXPECT_THAT(AboutZ(0.3 + 1e-5), Not(RotationNear(q, 1e-6)));
  EXPECT_NEAR(RotationAngleRad(AboutZ(0.1), AboutZ(0.4)), 0.3, 1e-15);
  EXPECT_NEAR(RotationAngleRad(AboutZ(0.0), AboutZ(1e-10)), 1e-10, 1e-22);  // no acos loss
}

TEST(RotationNear, ExplainsTheAngle) {
  EXPECT_THAT(::testing::DescribeMatcher<Eigen::Quaterniond>(RotationNear(AboutZ(0.0), 0.01)),
              HasSubstr("within 0.01 rad"));
  ::testing::StringMatchResultListener listener;
  EXPECT_FALSE(
      ::testing::ExplainMatchResult(RotationNear(AboutZ(0.0), 0.01), AboutZ(0.5), &listener));
  EXPECT_THAT(listener.str(), HasSubstr("0.5 rad away"));
}

TEST(RigidTransformNear, ChecksRotationAndTranslationSeparately) {
  const RigidTransform b_from_a(AboutZ(0.2), Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_THAT(b_from_a, RigidTransformNear(b_from_a, 0.0, 0.0));
  const RigidTransform moved(AboutZ(0.2), Eigen::Vector3d(1.0, 2.0, 3.001));
  EXPECT_THAT(moved, RigidTransformNear(b_from_a, 1e-9, 0.0011));
  EXPECT_THAT(moved, Not(RigidTransformNear(b_from_a, 1e-9, 0.0009)));
  const RigidTransform turned(AboutZ(0.21), b_from_a.translation_m());
  EXPECT_THAT(turned, Not(RigidTransformNear(b_from_a, 0.009, 1.0)));
  ::testing::StringMatchResultListener listener;
  EXPECT_FALSE(
      ::testing::ExplainMatchResult(RigidTransformNear(b_from_a, 1e-9, 1e-9), moved, &listener));
  EXPECT_THAT(listener.str(), HasSubstr("m away"));
}

TEST(ScopedAllocationCounter, CountsAllocationsWhileItLives) {
  if (!AllocationCountingAvailable())
    GTEST_SKIP() << "allocations are not counted under sanitizers";
  // Counts read into locals first: a failing EXPECT would allocate.
  const ScopedAllocationCounter outer;
  auto one = std::make_unique<int>(1);
  const ScopedAllocationCounter inner;
  const std::int64_t inner_before = inner.count();
  auto eight = std::make_unique<int[]>(8);
  const std::int64_t inner_after = inner.count();
  const std::int64_t outer_after = outer.count();
  EXPECT_EQ(inner_before, 0);
  EXPECT_EQ(inner_after, 1);
  EXPECT_EQ(outer_after, 2);
}

}  // namespace
}  // namespace mocap::testing
