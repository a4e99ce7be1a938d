#include "mocap/core/rigid_transform.h"

#include <algorithm>
#include <cmath>

namespace mocap {

Eigen::Matrix4d RigidTransform::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_matrix();
  m.topRightCorner<3, 1>() = translation_m_;
  return m;
}

double RotationDistanceRad(const RigidTransform& a, const RigidTransform& b) {
  const double w = std::abs((a.rotation().conjugate() * b.rotation()).w());
  return 2.0 * std::acos(std::min(1.0, w));
}

}  // namespace mocap
