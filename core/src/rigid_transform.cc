#include "mocap/core/rigid_transform.h"

#include <cmath>

namespace mocap {

Eigen::Matrix4d RigidTransform::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_matrix();
  m.topRightCorner<3, 1>() = translation_m_;
  return m;
}

double RotationDistanceRad(const RigidTransform& a, const RigidTransform& b) {
  // atan2 rather than acos(|w|): acos is ill-conditioned near 1 and cannot
  // resolve angles below ~3e-8 rad (a rotation's distance to itself came out
  // as 3e-8).
  const Eigen::Quaterniond relative = a.rotation().conjugate() * b.rotation();
  return 2.0 * std::atan2(relative.vec().norm(), std::abs(relative.w()));
}

}  // namespace mocap
