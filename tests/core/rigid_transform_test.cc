#include "mocap/core/rigid_transform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "mocap/testing/matchers.h"
#include "mocap/testing/random_motion.h"

namespace mocap {
namespace {

using mocap::testing::RandomRotation;

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-12;
constexpr int kTrials = 500;

Eigen::Vector3d RandomVector(std::mt19937& rng, double scale = 2.0) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return {u(rng), u(rng), u(rng)};
}

RigidTransform RandomTransform(std::mt19937& rng) {
  return {RandomRotation(rng), RandomVector(rng)};
}

TEST(RigidTransformTest, DefaultIsIdentity) {
  const RigidTransform t;
  EXPECT_EQ(t.ToMatrix(), Eigen::Matrix4d::Identity());
  const Eigen::Vector3d p(1.0, -2.0, 3.0);
  EXPECT_EQ(t * p, p);
  EXPECT_EQ(RigidTransform::Identity().ToMatrix(), Eigen::Matrix4d::Identity());
}

TEST(RigidTransformTest, FromTranslationAndFromRotation) {
  const Eigen::Vector3d t(0.1, 0.2, 0.3);
  const Eigen::Vector3d p(1.0, 0.0, 0.0);
  EXPECT_TRUE((RigidTransform::FromTranslation(t) * p).isApprox(p + t, kTol));
  // 90 degrees about z takes x to y.
  const Eigen::Quaterniond rz(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()));
  EXPECT_LT((RigidTransform::FromRotation(rz) * p - Eigen::Vector3d::UnitY()).norm(), kTol);
}

TEST(RigidTransformTest, ConstructorNormalisesQuaternion) {
  std::mt19937 rng(1);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond q = RandomRotation(rng);
    Eigen::Quaterniond scaled(q.coeffs() * 3.7);
    const RigidTransform t(scaled, Eigen::Vector3d::Zero());
    EXPECT_NEAR(t.rotation().norm(), 1.0, kTol);
    EXPECT_LT((t.rotation_matrix() - q.toRotationMatrix()).norm(), kTol);
  }
}

TEST(RigidTransformTest, MatrixConstructorAgreesWithQuaternion) {
  std::mt19937 rng(2);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Quaterniond q = RandomRotation(rng);
    const Eigen::Vector3d t = RandomVector(rng);
    EXPECT_THAT(RigidTransform(q.toRotationMatrix(), t),
                testing::RigidTransformNear(RigidTransform(q, t), kTol, kTol));
  }
}

TEST(RigidTransformTest, InverseTimesSelfIsIdentity) {
  std::mt19937 rng(3);
  for (int i = 0; i < kTrials; ++i) {
    const RigidTransform b_from_a = RandomTransform(rng);
    EXPECT_THAT(b_from_a.Inverse() * b_from_a,
                testing::RigidTransformNear(RigidTransform(), kTol, kTol));
    EXPECT_THAT(b_from_a * b_from_a.Inverse(),
                testing::RigidTransformNear(RigidTransform(), kTol, kTol));
    // Inverse undoes application.
    const Eigen::Vector3d p_in_a = RandomVector(rng);
    EXPECT_LT((b_from_a.Inverse() * (b_from_a * p_in_a) - p_in_a).norm(), kTol);
    // Inverse of inverse is the original.
    EXPECT_THAT(b_from_a.Inverse().Inverse(), testing::RigidTransformNear(b_from_a, kTol, kTol));
  }
}

TEST(RigidTransformTest, InverseMatchesMatrixInverse) {
  std::mt19937 rng(4);
  for (int i = 0; i < kTrials; ++i) {
    const RigidTransform t = RandomTransform(rng);
    EXPECT_LT((t.Inverse().ToMatrix() - t.ToMatrix().inverse()).cwiseAbs().maxCoeff(), 1e-11);
  }
}

TEST(RigidTransformTest, CompositionIsAssociative) {
  std::mt19937 rng(5);
  for (int i = 0; i < kTrials; ++i) {
    const RigidTransform d_from_c = RandomTransform(rng);
    const RigidTransform c_from_b = RandomTransform(rng);
    const RigidTransform b_from_a = RandomTransform(rng);
    EXPECT_THAT((d_from_c * c_from_b) * b_from_a,
                testing::RigidTransformNear(d_from_c * (c_from_b * b_from_a), kTol, kTol));
  }
}

TEST(RigidTransformTest, ComposingThenApplyingEqualsApplyingTwice) {
  std::mt19937 rng(6);
  for (int i = 0; i < kTrials; ++i) {
    const RigidTransform c_from_b = RandomTransform(rng);
    const RigidTransform b_from_a = RandomTransform(rng);
    const Eigen::Vector3d p_in_a = RandomVector(rng);
    const RigidTransform c_from_a = c_from_b * b_from_a;
    const Eigen::Vector3d p_in_b = b_from_a * p_in_a;
    EXPECT_LT((c_from_a * p_in_a - c_from_b * p_in_b).norm(), kTol);
  }
}

TEST(RigidTransformTest, CompositionIsNotCommutative) {
  // Guards against an operator* that multiplies in the wrong order: with
  // these two transforms the orders differ.
  const RigidTransform rot = RigidTransform::FromRotation(
      Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ())));
  const RigidTransform shift = RigidTransform::FromTranslation(Eigen::Vector3d(1.0, 0.0, 0.0));
  const Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  // rot * shift: shift first, then rotate: (1,0,0) -> (0,1,0).
  EXPECT_LT(((rot * shift) * origin - Eigen::Vector3d(0.0, 1.0, 0.0)).norm(), kTol);
  // shift * rot: rotate first (origin stays), then shift.
  EXPECT_LT(((shift * rot) * origin - Eigen::Vector3d(1.0, 0.0, 0.0)).norm(), kTol);
}

TEST(RigidTransformTest, ToMatrixAgreesWithEigenIsometry) {
  std::mt19937 rng(7);
  for (int i = 0; i < kTrials; ++i) {
    const Eigen::Quaterniond q = RandomRotation(rng);
    const Eigen::Vector3d t = RandomVector(rng);
    const RigidTransform b_from_a(q, t);
    Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
    iso.rotate(q);
    iso.pretranslate(t);
    EXPECT_LT((b_from_a.ToMatrix() - iso.matrix()).cwiseAbs().maxCoeff(), kTol);
    // Bottom row is exactly (0, 0, 0, 1).
    EXPECT_EQ(b_from_a.ToMatrix().row(3), Eigen::RowVector4d(0, 0, 0, 1));

    const Eigen::Vector3d p = RandomVector(rng);
    EXPECT_LT((b_from_a * p - iso * p).norm(), kTol);

    // Composition agrees with the matrix product.
    const RigidTransform c_from_b = RandomTransform(rng);
    EXPECT_LT(((c_from_b * b_from_a).ToMatrix() - c_from_b.ToMatrix() * iso.matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              kTol);
  }
}

TEST(RotationDistanceTest, ZeroForSameRotationAndSignFlip) {
  std::mt19937 rng(8);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Quaterniond q = RandomRotation(rng);
    const RigidTransform a(q, RandomVector(rng));
    // Translation does not count; -q is the same rotation.
    const RigidTransform b(Eigen::Quaterniond(-q.coeffs()), RandomVector(rng));
    EXPECT_LT(RotationDistanceRad(a, a), 1e-15);
    EXPECT_LT(RotationDistanceRad(a, b), 1e-15);
  }
}

TEST(RotationDistanceTest, RecoversKnownAngle) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> angle_dist(0.0, kPi);
  for (int i = 0; i < kTrials; ++i) {
    const RigidTransform a(RandomRotation(rng), RandomVector(rng));
    const Eigen::Vector3d axis = RandomVector(rng).normalized();
    const double angle = angle_dist(rng);
    const RigidTransform delta =
        RigidTransform::FromRotation(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)));
    // Relative rotation on either side, and symmetric in its arguments.
    EXPECT_NEAR(RotationDistanceRad(a, a * delta), angle, 1e-9);
    EXPECT_NEAR(RotationDistanceRad(a, delta * a), angle, 1e-9);
    EXPECT_NEAR(RotationDistanceRad(a * delta, a), angle, 1e-9);
  }
}

TEST(RotationDistanceTest, AnglesNearPiStayInRange) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  for (double angle : {kPi - 1e-6, kPi, kPi + 1e-6, 1.5 * kPi}) {
    const RigidTransform delta =
        RigidTransform::FromRotation(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)));
    const double d = RotationDistanceRad(RigidTransform(), delta);
    EXPECT_GE(d, 0.0);
    EXPECT_LE(d, kPi);
    // An angle beyond pi is the same as 2 pi - angle the other way round.
    EXPECT_NEAR(d, angle <= kPi ? angle : 2 * kPi - angle, 1e-9);
  }
}

TEST(RotationDistanceTest, ResolvesTinyAngles) {
  // Callers compare rotations at 1e-9 and below; the distance must resolve
  // such angles (an acos(w) formula cannot below ~1e-8).
  std::mt19937 rng(10);
  for (double angle : {1e-13, 1e-11, 1e-10, 3e-9, 1e-8, 1e-7}) {
    for (int i = 0; i < 20; ++i) {
      const RigidTransform a(RandomRotation(rng), Eigen::Vector3d::Zero());
      const Eigen::Vector3d axis = RandomVector(rng).normalized();
      const RigidTransform b =
          a * RigidTransform::FromRotation(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)));
      EXPECT_NEAR(RotationDistanceRad(a, b), angle, 1e-14 + 1e-3 * angle) << "angle " << angle;
    }
  }
}

TEST(RotationDistanceTest, TriangleInequality) {
  std::mt19937 rng(11);
  for (int i = 0; i < kTrials; ++i) {
    const RigidTransform a = RandomTransform(rng);
    const RigidTransform b = RandomTransform(rng);
    const RigidTransform c = RandomTransform(rng);
    EXPECT_LE(RotationDistanceRad(a, c),
              RotationDistanceRad(a, b) + RotationDistanceRad(b, c) + 1e-12);
  }
}

}  // namespace
}  // namespace mocap
