#include "mocap/core/euler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "mocap/testing/matchers.h"

namespace mocap {
namespace {

const std::vector<EulerOrder> kAllOrders = {EulerOrder::kXYZ, EulerOrder::kXZY, EulerOrder::kYXZ,
                                            EulerOrder::kYZX, EulerOrder::kZXY, EulerOrder::kZYX};

// Elementary rotations written out by hand (right-handed, active), so the
// convention is checked independently of Eigen::AngleAxis.
Eigen::Matrix3d ElementaryRotation(int axis, double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  Eigen::Matrix3d r;
  switch (axis) {
    case 0:
      r << 1, 0, 0, 0, c, -s, 0, s, c;
      break;
    case 1:
      r << c, 0, s, 0, 1, 0, -s, 0, c;
      break;
    default:
      r << c, -s, 0, s, c, 0, 0, 0, 1;
      break;
  }
  return r;
}

// Difference of two angles, wrapped to [-pi, pi].
double AngleDiff(double a, double b) { return std::remainder(a - b, 2.0 * kPi); }

std::string Name(EulerOrder order) { return std::string(EulerOrderName(order)); }

TEST(EulerOrderTest, AxesAndNamesAgree) {
  std::set<std::string> names;
  for (EulerOrder order : kAllOrders) {
    const auto axes = EulerAxes(order);
    const std::string name = Name(order);
    ASSERT_EQ(name.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(name[i], "XYZ"[axes[i]]) << name;
    }
    // A permutation of the three axes.
    EXPECT_EQ(std::set<int>(axes.begin(), axes.end()), (std::set<int>{0, 1, 2}));
    names.insert(name);
  }
  EXPECT_EQ(names.size(), 6u);
  EXPECT_EQ(EulerOrderName(EulerOrder::kXYZ), "XYZ");
  EXPECT_EQ(EulerOrderName(EulerOrder::kZYX), "ZYX");
  EXPECT_EQ(EulerAxes(EulerOrder::kYZX), (std::array<int, 3>{1, 2, 0}));
}

TEST(EulerOrderTest, ParseRoundTripsAndIgnoresCase) {
  for (EulerOrder order : kAllOrders) {
    const std::string upper = Name(order);
    std::string lower;
    for (char c : upper) lower += static_cast<char>(c - 'A' + 'a');
    std::string mixed = lower;
    mixed[1] = upper[1];
    EXPECT_EQ(ParseEulerOrder(upper), order) << upper;
    EXPECT_EQ(ParseEulerOrder(lower), order) << lower;
    EXPECT_EQ(ParseEulerOrder(mixed), order) << mixed;
  }
}

TEST(EulerOrderTest, ParseRejectsNonOrders) {
  for (const char* text :
       {"XYQ", "XXY", "", "XYZW", "XY", "xyzx", " XYZ", "XYZ ", "ZZZ", "123", "X Y"}) {
    EXPECT_EQ(ParseEulerOrder(text), std::nullopt) << "'" << text << "'";
  }
}

TEST(EulerOrderTest, FromAxesInvertsEulerAxes) {
  for (EulerOrder order : kAllOrders) {
    const auto axes = EulerAxes(order);
    EXPECT_EQ(EulerOrderFromAxes(axes[0], axes[1], axes[2]), order) << Name(order);
  }
  EXPECT_EQ(EulerOrderFromAxes(2, 0, 1), EulerOrder::kZXY);
  EXPECT_EQ(EulerOrderFromAxes(0, 0, 1), std::nullopt);
  EXPECT_EQ(EulerOrderFromAxes(0, 1, 1), std::nullopt);
  EXPECT_EQ(EulerOrderFromAxes(0, 1, 3), std::nullopt);
  EXPECT_EQ(EulerOrderFromAxes(-1, 1, 2), std::nullopt);
}

TEST(RotationFromEulerTest, MatchesProductInDocumentedOrder) {
  std::mt19937 rng(101);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  for (EulerOrder order : kAllOrders) {
    const auto axes = EulerAxes(order);
    for (int trial = 0; trial < 300; ++trial) {
      const Eigen::Vector3d a(angle(rng), angle(rng), angle(rng));
      // XYZ means Rx(a0) * Ry(a1) * Rz(a2).
      const Eigen::Matrix3d expected = ElementaryRotation(axes[0], a[0]) *
                                       ElementaryRotation(axes[1], a[1]) *
                                       ElementaryRotation(axes[2], a[2]);
      const Eigen::Matrix3d actual = RotationFromEuler(order, a).toRotationMatrix();
      ASSERT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-12)
          << Name(order) << " angles " << a.transpose();
      // Same thing with Eigen's AngleAxis.
      const Eigen::Quaterniond aa = Eigen::AngleAxisd(a[0], Eigen::Vector3d::Unit(axes[0])) *
                                    Eigen::AngleAxisd(a[1], Eigen::Vector3d::Unit(axes[1])) *
                                    Eigen::AngleAxisd(a[2], Eigen::Vector3d::Unit(axes[2]));
      ASSERT_THAT(RotationFromEuler(order, a), testing::RotationNear(aa, 1e-12));
    }
  }
}

TEST(RotationFromEulerTest, LastAxisActsFirstOnVectors) {
  // XYZ with 90 degrees about x and about z: Rz first takes x to y, then Rx
  // takes y to z. Applying in the other order would give y.
  const Eigen::Quaterniond q =
      RotationFromEuler(EulerOrder::kXYZ, Eigen::Vector3d(kPi / 2, 0.0, kPi / 2));
  EXPECT_LT((q * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  const Eigen::Quaterniond q2 =
      RotationFromEuler(EulerOrder::kZYX, Eigen::Vector3d(kPi / 2, 0.0, kPi / 2));
  EXPECT_LT((q2 * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(EulerFromRotationTest, ReproducesRotationForRandomAngles) {
  std::mt19937 rng(202);
  // Wider than the principal range, so wrapping is exercised too.
  std::uniform_real_distribution<double> angle(-2.0 * kPi, 2.0 * kPi);
  for (EulerOrder order : kAllOrders) {
    double worst = 0.0;
    for (int trial = 0; trial < 2000; ++trial) {
      const Eigen::Vector3d a(angle(rng), angle(rng), angle(rng));
      const Eigen::Quaterniond q = RotationFromEuler(order, a);
      const Eigen::Vector3d b = EulerFromRotation(order, q);
      worst = std::max(worst, testing::RotationAngleRad(RotationFromEuler(order, b), q));
      ASSERT_GE(b[1], -kPi / 2) << Name(order);
      ASSERT_LE(b[1], kPi / 2) << Name(order);
      for (int i : {0, 2}) {
        ASSERT_GE(b[i], -kPi);
        ASSERT_LE(b[i], kPi);
      }
    }
    EXPECT_LT(worst, 1e-9) << Name(order);
  }
}

TEST(EulerFromRotationTest, ReproducesRotationInGimbalLock) {
  std::mt19937 rng(303);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  for (EulerOrder order : kAllOrders) {
    for (double middle :
         {kPi / 2, -kPi / 2, DegToRad(90.0), DegToRad(-90.0), DegToRad(270.0), DegToRad(-270.0)}) {
      for (int trial = 0; trial < 200; ++trial) {
        const Eigen::Vector3d a(angle(rng), middle, angle(rng));
        const Eigen::Quaterniond q = RotationFromEuler(order, a);
        const Eigen::Vector3d b = EulerFromRotation(order, q);
        ASSERT_THAT(RotationFromEuler(order, b), testing::RotationNear(q, 1e-9))
            << Name(order) << " angles " << a.transpose() << " -> " << b.transpose();
        ASSERT_LE(std::abs(b[1]), kPi / 2) << Name(order);
        // In gimbal lock the middle angle is +-90 degrees.
        ASSERT_NEAR(std::abs(b[1]), kPi / 2, 1e-7) << Name(order);
      }
    }
  }
}

TEST(EulerFromRotationTest, ReproducesRotationNearGimbalLock) {
  std::mt19937 rng(404);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  for (EulerOrder order : kAllOrders) {
    for (double offset : {1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-12, 1e-13, 1e-15}) {
      for (double sign : {1.0, -1.0}) {
        for (int trial = 0; trial < 50; ++trial) {
          const Eigen::Vector3d a(angle(rng), sign * (kPi / 2 - offset), angle(rng));
          const Eigen::Quaterniond q = RotationFromEuler(order, a);
          const Eigen::Vector3d b = EulerFromRotation(order, q);
          ASSERT_THAT(RotationFromEuler(order, b), testing::RotationNear(q, 1e-9))
              << Name(order) << " offset " << offset << " angles " << a.transpose() << " -> "
              << b.transpose();
        }
      }
    }
  }
}

TEST(EulerFromRotationTest, AnglesRoundTripInsidePrincipalRange) {
  std::mt19937 rng(505);
  // Stay clear of the lock, where only a +- c is defined.
  std::uniform_real_distribution<double> outer(-kPi, kPi);
  std::uniform_real_distribution<double> middle(-kPi / 2 + 1e-3, kPi / 2 - 1e-3);
  for (EulerOrder order : kAllOrders) {
    for (int trial = 0; trial < 2000; ++trial) {
      const Eigen::Vector3d a(outer(rng), middle(rng), outer(rng));
      const Eigen::Vector3d b = EulerFromRotation(order, RotationFromEuler(order, a));
      for (int i = 0; i < 3; ++i) {
        // Compare modulo 2 pi: -pi and pi are the same angle.
        ASSERT_NEAR(AngleDiff(b[i], a[i]), 0.0, 1e-9)
            << Name(order) << " angles " << a.transpose() << " -> " << b.transpose();
      }
      ASSERT_NEAR(b[1], a[1], 1e-9);
    }
  }
}

TEST(EulerFromRotationTest, SingleAxisAnglesComeBackInTheirSlot) {
  for (EulerOrder order : kAllOrders) {
    for (int slot = 0; slot < 3; ++slot) {
      Eigen::Vector3d a = Eigen::Vector3d::Zero();
      a[slot] = 0.3;
      const Eigen::Vector3d b = EulerFromRotation(order, RotationFromEuler(order, a));
      EXPECT_LT((b - a).norm(), 1e-12) << Name(order) << " slot " << slot;
    }
  }
}

TEST(EulerFromRotationTest, IdentityAndSignAndScaleOfQuaternion) {
  std::mt19937 rng(606);
  std::uniform_real_distribution<double> angle(-1.0, 1.0);
  for (EulerOrder order : kAllOrders) {
    EXPECT_LT(EulerFromRotation(order, Eigen::Quaterniond::Identity()).norm(), 1e-15);
    for (int trial = 0; trial < 100; ++trial) {
      const Eigen::Vector3d a(angle(rng), angle(rng), angle(rng));
      const Eigen::Quaterniond q = RotationFromEuler(order, a);
      // -q is the same rotation; a non-unit quaternion is normalised.
      const Eigen::Quaterniond neg(-q.coeffs());
      const Eigen::Quaterniond scaled(2.5 * q.coeffs());
      EXPECT_LT((EulerFromRotation(order, neg) - a).norm(), 1e-12);
      EXPECT_LT((EulerFromRotation(order, scaled) - a).norm(), 1e-12);
    }
  }
}

TEST(EulerTest, DegreeConversions) {
  EXPECT_DOUBLE_EQ(DegToRad(180.0), kPi);
  EXPECT_DOUBLE_EQ(RadToDeg(kPi / 2), 90.0);
  std::mt19937 rng(707);
  std::uniform_real_distribution<double> deg(-720.0, 720.0);
  for (int i = 0; i < 100; ++i) {
    const double d = deg(rng);
    EXPECT_NEAR(RadToDeg(DegToRad(d)), d, 1e-12);
  }
}

}  // namespace
}  // namespace mocap
