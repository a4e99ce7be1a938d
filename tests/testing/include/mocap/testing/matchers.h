// GoogleMock matchers for rotations and rigid transforms, describing the
// difference (angle, distance) on failure.
#pragma once

#include <gmock/gmock.h>

#include <Eigen/Geometry>
#include <cmath>
#include <ostream>

#include "mocap/core/rigid_transform.h"

namespace mocap::testing {

// Angle (rad, in [0, pi]) of the rotation taking a to b. The atan2 form stays
// accurate near 0, where acos(w) loses everything below ~1e-8.
inline double RotationAngleRad(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

// Matches a quaternion within `max_angle_rad` of `expected` (q and -q are the
// same rotation).
MATCHER_P2(RotationNear, expected, max_angle_rad,
           "is a rotation within " + ::testing::PrintToString(max_angle_rad) +
               " rad of (w x y z) " + ::testing::PrintToString(Eigen::Quaterniond(expected).w()) +
               " " + ::testing::PrintToString(Eigen::Quaterniond(expected).x()) + " " +
               ::testing::PrintToString(Eigen::Quaterniond(expected).y()) + " " +
               ::testing::PrintToString(Eigen::Quaterniond(expected).z())) {
  const Eigen::Quaterniond actual(arg);
  const double angle_rad = RotationAngleRad(actual, Eigen::Quaterniond(expected));
  *result_listener << "whose (w x y z) is " << actual.w() << " " << actual.x() << " " << actual.y()
                   << " " << actual.z() << ", " << angle_rad << " rad away";
  return angle_rad <= max_angle_rad;
}

// Matches a RigidTransform whose rotation is within `max_rotation_rad` and
// whose translation is within `max_translation_m` (Euclidean) of `expected`'s.
MATCHER_P3(RigidTransformNear, expected, max_rotation_rad, max_translation_m,
           "is a rigid transform within " + ::testing::PrintToString(max_rotation_rad) +
               " rad and " + ::testing::PrintToString(max_translation_m) +
               " m of the expected one") {
  const RigidTransform& actual = arg;
  const RigidTransform& wanted = expected;
  const double angle_rad = RotationAngleRad(actual.rotation(), wanted.rotation());
  const double distance_m = (actual.translation_m() - wanted.translation_m()).norm();
  *result_listener << "whose rotation is " << angle_rad << " rad and translation " << distance_m
                   << " m away (translation " << actual.translation_m().transpose() << ", expected "
                   << wanted.translation_m().transpose() << ")";
  return angle_rad <= max_rotation_rad && distance_m <= max_translation_m;
}

}  // namespace mocap::testing
