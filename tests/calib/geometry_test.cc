#include "mocap/calib/geometry.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "mocap/testing/random_motion.h"

namespace mocap::calib {
namespace {

Eigen::Vector3d RandomVector(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return {u(rng), u(rng), u(rng)};
}

// Rays from cameras scattered around a point, through it.
std::vector<WorldRay> RaysThrough(const Eigen::Vector3d& point, int count, std::mt19937& rng) {
  std::vector<WorldRay> rays;
  for (int i = 0; i < count; ++i) {
    WorldRay ray;
    ray.origin_m = point + RandomVector(rng, 5.0);
    ray.direction = (point - ray.origin_m).normalized();
    rays.push_back(ray);
  }
  return rays;
}

double SumSquaredDistances(const std::vector<WorldRay>& rays, const Eigen::Vector3d& x) {
  double sum = 0.0;
  for (const WorldRay& r : rays) sum += RayDistance(r, x) * RayDistance(r, x);
  return sum;
}

TEST(IntersectRaysTest, ExactIntersectionIsRecovered) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d point = RandomVector(rng, 2.0);
    const std::vector<WorldRay> rays = RaysThrough(point, 2 + trial % 5, rng);
    const auto x = IntersectRays(rays);
    ASSERT_TRUE(x.has_value());
    EXPECT_LT((*x - point).norm(), 1e-9) << "trial " << trial;
  }
}

TEST(IntersectRaysTest, DirectionsNeedNotBeUnitLength) {
  std::mt19937 rng(2);
  const Eigen::Vector3d point(0.3, -0.2, 1.1);
  std::vector<WorldRay> rays = RaysThrough(point, 3, rng);
  rays[0].direction *= 7.5;
  rays[1].direction *= 0.01;
  const auto x = IntersectRays(rays);
  ASSERT_TRUE(x.has_value());
  EXPECT_LT((*x - point).norm(), 1e-9);
}

TEST(IntersectRaysTest, NoisyRaysGiveTheLeastSquaresPoint) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector3d point = RandomVector(rng, 1.0);
    std::vector<WorldRay> rays = RaysThrough(point, 6, rng);
    for (WorldRay& r : rays) {
      r.direction += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      r.direction.normalize();
    }
    const auto x = IntersectRays(rays);
    ASSERT_TRUE(x.has_value());
    // The gradient of the sum of squared distances vanishes there ...
    Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
    for (const WorldRay& r : rays) {
      const Eigen::Vector3d d = r.direction.normalized();
      gradient += (Eigen::Matrix3d::Identity() - d * d.transpose()) * (*x - r.origin_m);
    }
    EXPECT_LT(gradient.norm(), 1e-10);
    // ... and it is a minimum: any step increases the cost.
    const double cost = SumSquaredDistances(rays, *x);
    for (int k = 0; k < 3; ++k) {
      for (const double step : {-1e-3, 1e-3}) {
        EXPECT_GT(SumSquaredDistances(rays, *x + step * Eigen::Vector3d::Unit(k)), cost);
      }
    }
    EXPECT_LT((*x - point).norm(), 0.2);  // near the true point (5 m rays, 0.01 rad noise)
  }
}

TEST(IntersectRaysTest, ParallelRaysHaveNoIntersection) {
  const Eigen::Vector3d d = Eigen::Vector3d(1.0, 2.0, -0.5).normalized();
  const std::vector<WorldRay> two = {{{0.0, 0.0, 0.0}, d}, {{1.0, 0.0, 0.0}, d}};
  EXPECT_FALSE(IntersectRays(two).has_value());
  const std::vector<WorldRay> antiparallel = {{{0.0, 0.0, 0.0}, d}, {{0.0, 1.0, 0.0}, -d}};
  EXPECT_FALSE(IntersectRays(antiparallel).has_value());
  const std::vector<WorldRay> three = {
      {{0.0, 0.0, 0.0}, d}, {{1.0, 0.0, 0.0}, d}, {{0.0, 0.0, 3.0}, 2.0 * d}};
  EXPECT_FALSE(IntersectRays(three).has_value());
  // Nearly parallel but not quite (1 degree) still intersect.
  const Eigen::Vector3d tilted =
      Eigen::AngleAxisd(std::numbers::pi / 180.0, Eigen::Vector3d::UnitZ()) *
      Eigen::Vector3d::UnitX();
  const std::vector<WorldRay> narrow = {{{0.0, 0.0, 0.0}, Eigen::Vector3d::UnitX()},
                                        {{0.0, -0.1, 0.0}, tilted}};
  const auto x = IntersectRays(narrow);
  ASSERT_TRUE(x.has_value());
  EXPECT_NEAR(x->y(), 0.0, 1e-9);
  EXPECT_NEAR(x->x(), 0.1 / std::tan(std::numbers::pi / 180.0), 1e-6);
}

TEST(IntersectRaysTest, FewerThanTwoRaysHaveNoIntersection) {
  EXPECT_FALSE(IntersectRays({}).has_value());
  const std::vector<WorldRay> one = {{{0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}}};
  EXPECT_FALSE(IntersectRays(one).has_value());
}

TEST(RayDistanceTest, IsThePerpendicularDistance) {
  const WorldRay ray{{1.0, 2.0, 3.0}, Eigen::Vector3d(0.0, 0.0, 2.0)};  // not unit length
  EXPECT_NEAR(RayDistance(ray, {1.0, 2.0, 3.0}), 0.0, 1e-15);
  EXPECT_NEAR(RayDistance(ray, {1.0, 2.0, 10.0}), 0.0, 1e-15);
  EXPECT_NEAR(RayDistance(ray, {1.3, 2.4, 7.0}), 0.5, 1e-12);
  std::mt19937 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    WorldRay r{RandomVector(rng, 3.0), RandomVector(rng, 1.0).normalized()};
    // A point at a known offset perpendicular to the ray, some way along it.
    Eigen::Vector3d perpendicular = r.direction.unitOrthogonal();
    perpendicular = Eigen::AngleAxisd(trial, r.direction) * perpendicular;
    const Eigen::Vector3d p = r.origin_m + 2.5 * r.direction + 0.37 * perpendicular;
    EXPECT_NEAR(RayDistance(r, p), 0.37, 1e-12);
  }
}

TEST(AlignPointsTest, RigidRecoversAKnownTransform) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const RigidTransform b_from_a(testing::RandomRotation(rng), RandomVector(rng, 3.0));
    std::vector<Eigen::Vector3d> a, b;
    for (int i = 0; i < 3 + trial; ++i) {
      a.push_back(RandomVector(rng, 1.0));
      b.push_back(b_from_a * a.back());
    }
    const auto s = AlignPoints(a, b, /*with_scale=*/false);
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->scale, 1.0);
    EXPECT_LT(RotationDistanceRad(s->rigid, b_from_a), 1e-9);
    EXPECT_LT((s->rigid.translation_m() - b_from_a.translation_m()).norm(), 1e-9);
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_LT((s->Apply(a[i]) - b[i]).norm(), 1e-9);
  }
}

TEST(AlignPointsTest, WithScaleRecoversAKnownSimilarity) {
  std::mt19937 rng(6);
  for (const double scale : {0.37, 1.0, 2.7, 1000.0}) {
    const RigidTransform b_from_a(testing::RandomRotation(rng), RandomVector(rng, 3.0));
    std::vector<Eigen::Vector3d> a, b;
    for (int i = 0; i < 6; ++i) {
      a.push_back(RandomVector(rng, 1.0));
      b.push_back(b_from_a * (scale * a.back()));
    }
    const auto s = AlignPoints(a, b, /*with_scale=*/true);
    ASSERT_TRUE(s.has_value());
    EXPECT_NEAR(s->scale, scale, 1e-9 * scale);
    EXPECT_LT(RotationDistanceRad(s->rigid, b_from_a), 1e-9);
    EXPECT_LT((s->rigid.translation_m() - b_from_a.translation_m()).norm(), 1e-9 * scale);
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_LT((s->Apply(a[i]) - b[i]).norm(), 1e-8 * scale);
    }

    // Without scale the fit keeps scale 1 and only gets the rotation.
    const auto rigid = AlignPoints(a, b, /*with_scale=*/false);
    ASSERT_TRUE(rigid.has_value());
    EXPECT_EQ(rigid->scale, 1.0);
    EXPECT_LT(RotationDistanceRad(rigid->rigid, b_from_a), 1e-9);
  }
}

TEST(AlignPointsTest, ThreePlanarPointsAreEnough) {
  // An L-frame's three markers, a few millimetres tall, moved.
  const std::vector<Eigen::Vector3d> a = {{0.0, 0.0, 0.017}, {0.5, 0.0, 0.017}, {0.0, 0.3, 0.017}};
  const RigidTransform b_from_a(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1.0, 2.0, 3.0).normalized())),
      Eigen::Vector3d(0.1, 0.2, 0.3));
  std::vector<Eigen::Vector3d> b;
  for (const auto& p : a) b.push_back(b_from_a * p);
  const auto s = AlignPoints(a, b, false);
  ASSERT_TRUE(s.has_value());
  EXPECT_LT(RotationDistanceRad(s->rigid, b_from_a), 1e-9);
}

TEST(AlignPointsTest, AMirrorImageGetsAProperRotation) {
  std::mt19937 rng(7);
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 8; ++i) {
    a.push_back(RandomVector(rng, 1.0));
    b.push_back(Eigen::Vector3d(-a.back().x(), a.back().y(), a.back().z()));
  }
  const auto s = AlignPoints(a, b, false);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->rigid.rotation_matrix().determinant(), 1.0, 1e-12);
  double sum = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += (s->Apply(a[i]) - b[i]).squaredNorm();
  EXPECT_GT(std::sqrt(sum / 8.0), 0.05);  // a mirror image does not fit
}

TEST(AlignPointsTest, NoisyPointsFitClosely) {
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0.0, 1e-4);
  const RigidTransform b_from_a(testing::RandomRotation(rng), RandomVector(rng, 3.0));
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 50; ++i) {
    a.push_back(RandomVector(rng, 1.0));
    b.push_back(b_from_a * (1.5 * a.back()) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const auto s = AlignPoints(a, b, true);
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->scale, 1.5, 1e-4);
  EXPECT_LT(RotationDistanceRad(s->rigid, b_from_a), 1e-4);
}

TEST(AlignPointsTest, DegenerateInputHasNoSolution) {
  const std::vector<Eigen::Vector3d> line = {
      {0.0, 0.0, 0.0}, {1.0, 1.0, 0.0}, {2.0, 2.0, 0.0}, {-3.0, -3.0, 0.0}};
  EXPECT_FALSE(AlignPoints(line, line, false).has_value());
  EXPECT_FALSE(AlignPoints(line, line, true).has_value());
  const std::vector<Eigen::Vector3d> same(4, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_FALSE(AlignPoints(same, same, false).has_value());
  const std::vector<Eigen::Vector3d> two = {{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}};
  EXPECT_FALSE(AlignPoints(two, two, false).has_value());
  EXPECT_FALSE(AlignPoints({}, {}, true).has_value());
}

TEST(AlignPointsTest, MismatchedSizesHaveNoSolution) {
  const std::vector<Eigen::Vector3d> a = {
      {0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
  const std::vector<Eigen::Vector3d> b(a.begin(), a.begin() + 3);
  EXPECT_FALSE(AlignPoints(a, b, false).has_value());
  EXPECT_FALSE(AlignPoints(b, a, true).has_value());
}

}  // namespace
}  // namespace mocap::calib
